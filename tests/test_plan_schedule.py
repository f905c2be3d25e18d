"""The schedule of a night as an astronomer writes it (issue 19): parks that park, tracks
split in two that do not stop, the beam centre's coordinates at the epoch of observation, and
infeasibility messages that name what sets the time."""

import math
import textwrap
from pathlib import Path

import erfa
import numpy as np
import pytest
from click.testing import CliRunner

from fastplan_cli.app import run_plan
from fastplan_cli.cli import main
from fastplan_cli.errors import InfeasibleError
from fastplan_cli.input.request import parse_request
from fastplan_cli.plan import planner
from fastplan_cli.units import NS
from planio import read_plan

ROOT = Path(__file__).resolve().parents[1]
IERS = ROOT / "tests" / "golden" / "finals2000A-2026-12.txt"
M31 = '{ra: "00h42m44.3s", dec: "+41d16m09s"}'
M33 = '{ra: "01h33m50.9s", dec: "+30d39m36s"}'
T11 = 1797159600 * NS          # 2026-12-13T11:00:00Z


def plan_of(observations: str, tmp_path, name="r.yaml", rigid=False):
    """Plan ``observations``; ``rigid``: for a rigid cabin (``vibration: off``), where a test
    is about the schedule's own times and messages, not the shaping's."""
    text = "version: 1\n" + ("vibration: off\n" if rigid else "") + \
        "rate: 1 Hz\nobservations:\n" + textwrap.indent(
        textwrap.dedent(observations), "  ")
    path = tmp_path / name
    path.write_text(text)
    request = parse_request(text.encode(), str(path))
    plan, res = planner.build_plan(request, planner.Options(iers=IERS))
    return plan, res


def kinds(plan, observation=None):
    return [s.kind for s in plan.segments if observation in (None, s.observation)]


def at(seg, t_ns):
    return seg.feed.at(np.array([t_ns], dtype=np.int64)).p[0]


# ------------------------------------------------------------------------------------------
# Parks


PARK_BETWEEN = f"""\
- {{name: m31, mode: track, target: {M31}, start: 2026-12-13T11:00:00Z, duration: 10 min}}
- {{name: stow, mode: park{{extra}}}}
- {{name: m33, mode: track, target: {M33}, start: 2026-12-13T12:00:00Z, duration: 10 min}}
"""


def test_a_park_between_observations_stays_parked(tmp_path):
    """The feed stays at the park position until the latest departure that still reaches the
    next observation, and arrives exactly when its start segment begins."""
    plan, res = plan_of(PARK_BETWEEN.replace("{extra}", ""), tmp_path)
    park = res.config.park
    segs = plan.segments
    assert kinds(plan, "stow") == ["switch_focal", "switch_line", "hold"]
    assert kinds(plan, "m33")[:3] == ["switch_line", "switch_focal", "start"]
    hold = next(s for s in segs if s.observation == "stow" and s.kind == "hold")
    # Parked for the whole gap but the two moves (about 45 minutes), not 0 s.
    assert hold.duration_s > 2500
    for t in np.linspace(hold.start_ns, hold.end_ns, 7).round().astype(np.int64):
        assert np.allclose(at(hold, t), park, atol=1e-9)
    # No hold on the focal surface before m33: its switch ends where its start segment begins.
    i = segs.index(hold)
    assert segs[i + 1].start_ns == hold.end_ns
    start = next(s for s in segs if s.observation == "m33" and s.kind == "start")
    assert segs[i + 2].end_ns == start.start_ns
    assert all(a.end_ns == b.start_ns for a, b in zip(segs, segs[1:]))


def test_a_park_until_leaves_then(tmp_path):
    plan, res = plan_of(PARK_BETWEEN.replace("{extra}", ", until: 2026-12-13T11:30Z"), tmp_path)
    hold = [s for s in plan.segments if s.observation == "stow" and s.kind == "hold"]
    assert len(hold) == 1 and hold[0].end_ns == T11 + 1800 * NS
    # Leaving at 11:30, the feed waits at m33's start point instead.
    assert kinds(plan, "m33")[:4] == ["switch_line", "switch_focal", "hold", "start"]


def test_a_park_duration_counts_from_arrival(tmp_path):
    plan, _ = plan_of(PARK_BETWEEN.replace("{extra}", ", duration: 20 min"), tmp_path)
    stow = [s for s in plan.segments if s.observation == "stow"]
    assert stow[-1].kind == "hold" and stow[-1].duration_s == 1200.0
    assert stow[-1].start_ns == stow[-2].end_ns


def test_a_park_until_too_late_says_when_to_leave(tmp_path):
    with pytest.raises(InfeasibleError) as exc:
        plan_of(PARK_BETWEEN.replace("{extra}", ", until: 2026-12-13T11:59Z"), tmp_path,
                rigid=True)
    msg = str(exc.value)
    assert "'stow' leaves the park position at 2026-12-13T11:59:00Z" in msg
    assert "(its longest part: the feed moving 39.6 m at up to 400 mm/s)" in msg
    assert msg.endswith("or leave the park position by 2026-12-13T11:57:11Z ('until')")


def test_a_park_until_before_arrival(tmp_path):
    with pytest.raises(InfeasibleError, match=r"the feed reaches the park position at "
                       r"2026-12-13T11:13:\d\d.*after the park's 'until' "
                       r"\(2026-12-13T11:12:00Z\); put 'until' at 2026-12-13T11:13:\d\dZ or "
                       r"later, or leave it out"):
        plan_of(PARK_BETWEEN.replace("{extra}", ", until: 2026-12-13T11:12Z"), tmp_path,
                rigid=True)


def test_the_last_park_with_until_holds_the_plan_there(tmp_path):
    plan, res = plan_of(f"""\
        - {{name: m31, mode: track, target: {M31}, start: 2026-12-13T11:00:00Z, duration: 1 min}}
        - {{name: stow, mode: park, until: 2026-12-13T11:30Z}}
        """, tmp_path)
    assert plan.segments[-1].kind == "hold" and plan.end_ns == T11 + 1800 * NS
    assert np.allclose(at(plan.segments[-1], plan.end_ns), res.config.park)


# ------------------------------------------------------------------------------------------
# Back-to-back tracks of one source


SPLIT = f"""\
- {{name: b0329-a, mode: track, target: {M31}, start: 2026-12-13T11:00:00Z, duration: 2 min}}
- {{name: b0329-b, mode: track, target: {M31}, start: 2026-12-13T11:02:00Z, duration: 2 min}}
"""


def test_back_to_back_tracks_continue_without_stopping(tmp_path):
    plan, _ = plan_of(SPLIT, tmp_path)
    k = [(s.kind, s.observation) for s in plan.segments if s.kind in
         ("start", "observe", "termination")]
    assert k == [("start", "b0329-a"), ("observe", "b0329-a"), ("observe", "b0329-b"),
                 ("termination", "b0329-b")]
    a, b = (s for s in plan.segments if s.kind == "observe")
    assert a.end_ns == b.start_ns == T11 + 120 * NS
    assert a.start_ns == T11 and b.end_ns == T11 + 240 * NS
    # The feed's state is continuous through the boundary, and the same as one 4-min track.
    t = np.array([b.start_ns])
    fa, fb = a.feed.at(t), b.feed.at(t)
    for x, y in ((fa.p, fb.p), (fa.v, fb.v), (fa.a, fb.a)):
        assert np.allclose(x, y, rtol=0, atol=1e-12)
    whole, _ = plan_of(f"- {{name: w, mode: track, target: {M31}, start: 2026-12-13T11:00:00Z, "
                       "duration: 4 min}\n", tmp_path, "whole.yaml")
    w = next(s for s in whole.segments if s.kind == "observe")
    tt = np.linspace(T11, T11 + 240 * NS, 9).round().astype(np.int64)
    assert np.allclose(b.feed.at(tt).p, w.feed.at(tt).p, rtol=0, atol=1e-9)
    # Written: the boundary is on /segments; nothing else separates the two.
    out = tmp_path / "split.mcap"
    (tmp_path / "split.yaml").write_text("version: 1\nrate: 1 Hz\nobservations:\n" +
                                         textwrap.indent(SPLIT, "  "))
    run_plan(tmp_path / "split.yaml", out, None, None, IERS)
    segs = [m for _, m in read_plan(out).topics["/segments"]]
    obs = [(m["kind"], m["observation"], m["start_ns"]) for m in segs if m["kind"] == "observe"]
    assert obs == [("observe", "b0329-a", T11), ("observe", "b0329-b", T11 + 120 * NS)]


def test_tracks_with_a_gap_or_another_rotation_still_stop(tmp_path):
    gap, _ = plan_of(SPLIT.replace("11:02:00Z", "11:05:00Z"), tmp_path)
    assert "termination" in kinds(gap, "b0329-a") and "start" in kinds(gap, "b0329-b")
    turned = SPLIT.replace("duration: 2 min}\n-", "duration: 2 min, rotation: 0 deg}\n-", 1)
    with pytest.raises(InfeasibleError):
        # no time to stop, switch and start again (for a rigid cabin: shaped, the advice's
        # search would cost seconds more, tests/test_stages.py)
        plan_of(turned, tmp_path, rigid=True)


def test_a_split_track_out_of_reach_names_its_part(tmp_path):
    # M31 leaves the 40 deg limit at 15:06:44 that day: in the second part.
    late = SPLIT.replace("11:00:00Z", "15:03:00Z").replace("11:02:00Z", "15:05:00Z")
    with pytest.raises(InfeasibleError) as exc:
        plan_of(late, tmp_path)
    assert exc.value.observation == "b0329-b"


# ------------------------------------------------------------------------------------------
# Messages about too little time


def test_too_little_time_names_the_limiter_and_how_late(tmp_path):
    """Two tracks of one source at two rotations: the switch between them turns the
    multibeam by 29 deg, and that sets its duration; the previous track's termination ends
    after the next should start, which is said as such, not as 'leaving -0.9 s'."""
    text = f"""\
        - {{name: a, mode: track, target: {M31}, start: 2026-12-13T11:00:00Z, duration: 10 min,
            rotation: 0 deg}}
        - {{name: b, mode: track, target: {M31}, start: 2026-12-13T11:10:01Z, duration: 2 min,
            rotation: 29 deg}}
        """
    with pytest.raises(InfeasibleError) as exc:
        plan_of(text, tmp_path, rigid=True)
    msg = str(exc.value)
    assert "(the multibeam rotator turning" in msg and "deg at up to 0.5 deg/s)" in msg
    assert "'a' ends (its termination included) at 2026-12-13T11:10:0" in msg
    assert "after 'b' was to start" in msg and "leaving -" not in msg
    assert "the earliest start that works is 2026-12-13T11:1" in msg


# ------------------------------------------------------------------------------------------
# Coordinates at the epoch of observation


B1133 = ('{ra: "11h36m03.2477s", dec: "+15d51m04.48s", pm_ra_cosdec: -73.95 mas/yr, '
         'pm_dec: 368.05 mas/yr, epoch: J2000}')
T22 = 1797199200 * NS          # 2026-12-13T22:00:00Z


def test_beam_coordinates_carry_the_proper_motion(tmp_path):
    """PSR B1133+16 moves 9.9 arcsec in Dec from J2000.0 to 2026.95: /feed.ra/dec hold its
    place at the epoch of observation (against the first-order motion, an independent
    reckoning), and that is where the beam points (erfa.atco13 of the written coordinates,
    with no further motion), while the catalogue place is 10 arcsec off."""
    req = tmp_path / "b1133.yaml"
    req.write_text("version: 1\nrate: 1 Hz\natmosphere: none\nobservations:\n"
                   "  - {name: B1133+16, mode: track, "
                   f"target: {B1133}, start: 2026-12-13T22:00Z, duration: 1 min}}\n")
    out = tmp_path / "b1133.mcap"
    run_plan(req, out, None, None, IERS)
    data = read_plan(out)
    seg = np.array(data.column("/feed", "segment"))
    t = data.times("/feed")[seg == "observe"]
    ra = data.num("/feed", "ra")[seg == "observe"]
    dec = data.num("/feed", "dec")[seg == "observe"]
    ra0 = math.radians((11 + 36 / 60 + 3.2477 / 3600) * 15)
    dec0 = math.radians(15 + 51 / 60 + 4.48 / 3600)
    mas = math.radians(1 / 3.6e6)
    years = (t / NS - 946728000.0) / (365.25 * 86400)      # from J2000.0 (TT ~ UTC + 69 s)
    assert np.all(np.abs(dec - (dec0 + 368.05 * mas * years)) < 2 * mas)
    assert np.all(np.abs((ra - (ra0 - 73.95 * mas * years / math.cos(dec0))) *
                         math.cos(dec0)) < 2 * mas)
    assert abs(math.degrees(dec[0] - dec0) * 3600 - 9.88) < 0.05
    # Where the beam points: the feed axis against atco13 of the written place.
    axis = data.vec("/feed", "axis")[seg == "observe"]
    meta = data.metadata["fastplan"]
    dut1 = float(meta["dut1_s"])
    xp, yp = (math.radians(float(meta[f"polar_motion_{k}_arcsec"]) / 3600) for k in "xy")
    from fastplan_cli.input.config import load_config
    cfg = load_config("fast", ROOT)
    days, rem = np.divmod(t, 86400 * NS)
    jd1, jd2 = 2440587.5 + days, rem / NS / 86400

    def sep_arcsec(r, d):
        a, z, *_ = erfa.atco13(r, d, 0, 0, 0, 0, jd1, jd2, dut1, cfg.longitude, cfg.latitude,
                               cfg.height, xp, yp, 0, 0, 0, 1e6)
        s = np.stack([np.sin(z) * np.sin(a), np.sin(z) * np.cos(a), np.cos(z)], 1)
        return np.degrees(np.arccos(np.clip(np.sum(s * axis, 1), -1, 1))) * 3600

    assert sep_arcsec(ra, dec).max() < 0.05
    assert sep_arcsec(np.full(t.size, ra0), np.full(t.size, dec0)).min() > 9.0


# ------------------------------------------------------------------------------------------
# Earth orientation beyond the table


def test_earth_orientation_beyond_the_table_warns(tmp_path):
    """A config's table that misses the plan's dates falls back to 0 with a warning; the same
    table named with --iers is an error (it was asked for by name)."""
    from fastplan_cli.input.config import bundled_config_bytes
    cfg = tmp_path / "iers.yaml"
    text = bundled_config_bytes("fast").decode()
    assert "  # iers_table: finals2000A.all" in text
    cfg.write_text(text.replace("  # iers_table: finals2000A.all", f"  iers_table: {IERS}"))
    req = tmp_path / "late.yaml"
    req.write_text(f"version: 1\nconfig: {cfg}\nrate: 1 Hz\nobservations:\n"
                   '  - {name: crab, mode: track, target: {ra: "05h34m31.94s", dec: '
                   '"+22d00m52.2s"}, start: 2027-12-20T16:00:00Z, duration: 30 s}\n')
    r = CliRunner().invoke(main, ["plan", str(req), "-o", str(tmp_path / "p.mcap"), "--iers",
                                  str(IERS)])
    assert r.exit_code == 2 and "--iers: Earth orientation: MJD " in r.stderr, r.output
    assert not (tmp_path / "p.mcap").exists()
    r = CliRunner().invoke(main, ["plan", str(req), "-o", str(tmp_path / "p.mcap")])
    assert r.exit_code == 0, r.output
    lines = [x for x in r.stderr.splitlines() if x.startswith("warning:")]
    assert len(lines) == 1
    assert lines[0].startswith(f"warning: {req}: observation 'crab': Earth orientation: MJD ")
    assert "outside the IERS table" in lines[0] and "taken as 0" in lines[0]
    assert "outside the IERS table" in read_plan(tmp_path / "p.mcap").metadata[
        "fastplan"]["warnings"]
    # In a batch, in the JSON summary.
    import json
    r = CliRunner().invoke(main, ["batch", str(req), "--out-dir", str(tmp_path / "b"), "--json",
                                  "-q"])
    assert r.exit_code == 0, r.output
    result = json.loads(r.stdout)["results"][0]
    assert len(result["warnings"]) == 1 and "outside the IERS table" in result["warnings"][0]
    # And nothing when the table covers the date.
    ok = tmp_path / "ok.yaml"
    ok.write_text(req.read_text().replace("2027-12-20", "2026-12-13"))
    r = CliRunner().invoke(main, ["plan", str(ok), "-o", str(tmp_path / "q.mcap"), "--iers",
                                  str(IERS)])
    assert r.exit_code == 0 and "warning" not in r.stderr


# ------------------------------------------------------------------------------------------
# A map that has not risen yet


MAP = f"""\
- name: m31-map
  mode: otf
  target: {M31}
  start: START
  scan: {{direction: ra, speed: 15 arcsec/s, length: 30 arcmin, rows: 2,
          spacing: 21.66 arcmin}}
"""


def test_a_map_not_yet_risen_gets_the_window_of_the_whole_map(tmp_path):
    """M31 comes within 40 deg at 09:09:18 that day; a 30 arcmin map of it somewhat later.
    The message gives the window of the whole map and the starts that fit; a start a minute
    into it plans."""
    import re
    with pytest.raises(InfeasibleError) as exc:
        plan_of(MAP.replace("START", "2026-12-13T09:05:00Z"), tmp_path)
    msg = str(exc.value)
    assert "row 0 reaches zenith angle" in msg and "start it earlier or later" not in msg
    m = re.search(r"that day \(2026-12-13\) the whole map is within the limit from "
                  r"(\d\d:\d\d:\d\d) to (\d\d:\d\d:\d\d) UTC; it takes at least 4\.0 min "
                  r"\(without its transitions\), so start it between (\d\d:\d\d:\d\d) and "
                  r"(\d\d:\d\d:\d\d)$", msg)
    assert m, msg
    first, last, s0, s1 = m.groups()
    assert first == s0 and "09:09:18" < first < "09:20:00" and last > "15:00:00"
    h, mi, sec = (int(x) for x in first.split(":"))
    ok = f"2026-12-13T{h:02d}:{mi + 1:02d}:{sec:02d}Z"
    plan, _ = plan_of(MAP.replace("START", ok), tmp_path, "ok.yaml", rigid=True)
    assert kinds(plan).count("observe") == 2


def test_an_onoff_not_within_reach_gets_the_window_of_both_positions(tmp_path):
    text = f"""\
        - {{name: oo, mode: onoff, target: {M31}, off: {{ra_offset: 2 deg, dec_offset: 0 deg}},
            start: 2026-12-13T15:06:00Z, on_time: 60 s, off_time: 60 s, cycles: 1}}
        """
    with pytest.raises(InfeasibleError, match=r"the on and off positions are within the limit "
                       r"from 09:\d\d:\d\d to 15:06:\d\d UTC; it takes at least 2\.0 min "
                       r"\(without its transitions\), so start it between 09:\d\d:\d\d and "
                       r"15:04:\d\d$"):
        plan_of(text, tmp_path)
