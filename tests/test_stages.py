"""Stages of the paper (Sections 3.1-3.2): continuity at every junction, rest where the feed
must rest, the focal surface and the zenith-angle cap, switch durations against the feed's own
time-optimal bound, mechanism-limited switches, schedules that do not fit, and chaining."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli import motion
from fastplan_cli.plan.checks import violations
from fastplan_cli.errors import InfeasibleError, RequestError
from fastplan_cli.plan.planner import Options, build_plan, chunks
from fastplan_cli.input.request import parse_request
from fastplan_cli.units import NS

ROOT = Path(__file__).resolve().parents[1]
NIGHT = ROOT / "configs" / "requests" / "night-2026-12-13.yaml"
R = 162.15


def request(text, name="r.yaml", tmp=None):
    path = (tmp / name) if tmp is not None else Path(name)
    if tmp is not None:
        path.write_text(text)
    return parse_request(text.encode(), str(path))


def track(name, ra, dec, start, duration="2 min"):
    return (f"  - name: {name}\n    mode: track\n    target: {{ra: \"{ra}\", dec: \"{dec}\"}}\n"
            f"    start: {start}\n    duration: {duration}\n")


HEAD = "version: 1\nrate: 1 Hz\n"


@pytest.fixture(scope="module")
def night(example_build):
    return example_build(NIGHT.stem)


def states(seg, t_ns):
    return seg.feed.at(np.asarray(t_ns, dtype=np.int64))


def test_night_has_the_papers_sequence(night):
    plan, _ = night
    kinds = [s.kind for s in plan.segments]
    assert kinds[:6] == ["switch_line", "switch_focal", "hold", "start", "observe",
                         "termination"]
    assert kinds[-3:] == ["switch_focal", "switch_line", "hold"]
    names = [s.observation for s in plan.segments if s.kind == "observe"]
    assert names == ["cas-a", "m31", "3c48", "b0329-54", "crab", "3c147", "orion"]
    # Observations keep their requested start times.
    obs = [s for s in plan.segments if s.kind == "observe"]
    assert obs[0].start_ns == 1797157800 * NS and obs[-1].start_ns == 1797177600 * NS
    # Contiguous segments; the plan starts and ends on grid instants.
    for a, b in zip(plan.segments, plan.segments[1:]):
        assert a.end_ns == b.start_ns
    assert plan.start_ns % plan.period_ns == 0 and plan.end_ns % plan.period_ns == 0


def test_continuity_at_every_junction(night):
    plan, _ = night
    for a, b in zip(plan.segments, plan.segments[1:]):
        t = np.array([b.start_ns])
        x, y = states(a, t), states(b, t)
        assert np.linalg.norm(x.p - y.p) < 1e-9, (a.kind, b.kind)
        assert np.linalg.norm(x.v - y.v) < 1e-9, (a.kind, b.kind)
        assert np.linalg.norm(x.a - y.a) < 1e-9, (a.kind, b.kind)


def test_rest_surface_and_cap(night):
    plan, res = night
    cfg = res.config
    for seg in plan.segments:
        t = np.linspace(seg.start_ns, seg.end_ns, 200).astype(np.int64)
        x = states(seg, t)
        r = np.linalg.norm(x.p, axis=1)
        s = -x.p / r[:, None]
        za = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])
        assert za.max() <= cfg.max_zenith_angle + 1e-12
        parked = np.max(np.linalg.norm(x.p - cfg.park, axis=1)) < 1e-9
        if seg.kind != "switch_line" and not parked:
            assert np.max(np.abs(r - R)) < 1e-9, seg.kind
        if seg.kind in ("switch_line", "switch_focal", "hold"):
            ends = states(seg, np.array([seg.start_ns, seg.end_ns]))
            assert np.max(np.linalg.norm(ends.v, axis=1)) < 1e-12, seg.kind
            assert np.max(np.linalg.norm(ends.a, axis=1)) < 1e-12, seg.kind
        if seg.kind == "termination":
            end = states(seg, np.array([seg.end_ns]))
            assert np.linalg.norm(end.v) < 1e-12 and np.linalg.norm(end.a) < 1e-12
        if seg.kind == "start":
            beg = states(seg, np.array([seg.start_ns]))
            assert np.linalg.norm(beg.v) < 1e-12 and np.linalg.norm(beg.a) < 1e-12


def test_limits_on_the_sampled_output(night):
    plan, res = night
    for sp in chunks(plan, res.config, res.rule):
        assert violations(sp, res.config) == []


def test_switch_durations_against_the_feed_bound(night):
    plan, res = night
    lim = res.config.feed_limits["switch"]
    L = motion.Limits.of(lim)
    for seg in plan.segments:
        if not seg.kind.startswith("switch"):
            continue
        x = states(seg, np.array([seg.start_ns, seg.end_ns]))
        a, b = x.p
        if seg.kind == "switch_line":
            geom = motion.PathGeometry(float(np.linalg.norm(b - a)))
        else:
            ang = math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)
            geom = motion.PathGeometry(R * ang, 1 / R)
        bound = motion.path_min_time(geom, L).plan.profile.duration
        # The rigid move is the feed's own minimum (or, across the back-illumination ramp, the
        # A-B rotator's); shaped (the default config models the cabin's suspension), it takes
        # longer.
        rigid = seg.info.get("rigid_s", seg.duration_s)
        assert seg.duration_s >= rigid - 1e-9
        assert bound * (1 - 1e-12) <= rigid
        rigid_by = seg.info.get("rigid_limited_by", seg.info["limited_by"])
        if rigid_by == "feed":
            assert rigid <= 1.001 * bound + 1e-9
        else:
            assert rigid_by.startswith("A-B rotator")
    assert sum(s.info.get("rigid_limited_by", s.info.get("limited_by")) == "feed"
               for s in plan.segments if s.kind.startswith("switch")) >= 3


def test_mechanism_limited_switch_names_the_mechanism(tmp_path):
    text = (ROOT / "configs" / "fast.yaml").read_text()
    slow = text.replace("rate: 1.0 deg/s                   # ASSUMPTION (tracking needs about "
                        "0.004 deg/s", "rate: 0.02 deg/s  # (")
    assert slow != text
    cfg = tmp_path / "slow.yaml"
    cfg.write_text(slow)
    req = request(HEAD + f"config: {cfg}\nobservations:\n" +
                  track("crab", "05h34m31.94s", "+22d00m52.2s", "2026-12-13T16:00:00Z"),
                  tmp=tmp_path)
    plan, res = build_plan(req, Options())
    focal = next(s for s in plan.segments if s.kind == "switch_focal")
    assert focal.info.get("rigid_limited_by", focal.info["limited_by"]).startswith(
        "A-B rotator axis")
    assert focal.duration_s > focal.info["feed_min_s"] * 1.5
    for sp in chunks(plan, res.config, res.rule):
        assert violations(sp, res.config) == []
        assert np.max(np.abs(sp.ab[1])) <= math.radians(0.02) * (1 + 1e-9)


def test_too_little_time_says_the_earliest_start(tmp_path):
    obs = (track("3c147", "05h42m36.1s", "+49d51m07s", "2026-12-13T15:20:00Z") +
           track("orion", "05h35m17.3s", "-05d23m28s", "2026-12-13T15:24:00Z"))
    # For a rigid cabin: the shaped switch's advice is test_the_earliest_start_is_..., whose
    # searches cost seconds each.
    text = HEAD + "vibration: off\nobservations:\n" + obs
    with pytest.raises(InfeasibleError) as exc:
        build_plan(request(text), Options())
    msg = str(exc.value)
    assert msg.startswith("observation 'orion': the switch from '3c147' takes ")
    earliest = msg.rsplit("the earliest start that works is ", 1)[1]
    # The advice is right: planning with that start works.
    build_plan(request(text.replace("2026-12-13T15:24:00Z", earliest)), Options())


def _one_second_before(iso: str) -> str:
    import datetime as dt
    t = dt.datetime.fromisoformat(iso.replace("Z", "+00:00")) - dt.timedelta(seconds=1)
    return t.strftime("%Y-%m-%dT%H:%M:%SZ")


@pytest.mark.parametrize("first,second,vibration", [
    (("83.63 deg", "22.0 deg"), ("110.0 deg", "0.0 deg"), ""),   # the old advice was 6 s late
    (("60.0 deg", "50.0 deg"), ("100.0 deg", "5.0 deg"), "vibration: off\n"),   # also 6 s
    (("100.0 deg", "5.0 deg"), ("60.0 deg", "50.0 deg"), "vibration: off\n"),
])
def test_the_earliest_start_is_the_earliest_whole_second(first, second, vibration):
    """Planning at the advice works and one second before it does not, also where the target
    comes towards the feed (the switch shortens as the start moves later). The search is the
    same for a rigid and a shaped switch; the shaped one (whose duration steps as the shaper
    changes) is the first case, the others are rigid (a shaped advice costs 15-25 s each)."""
    def text(start):
        return HEAD + vibration + "observations:\n" + \
            track("a", *first, "2026-12-13T16:50:00Z", "60 s") + track("b", *second, start, "30 s")

    with pytest.raises(InfeasibleError) as exc:
        build_plan(request(text("2026-12-13T16:51:10Z")), Options())
    assert str(exc.value).startswith("observation 'b': the switch from 'a' takes ")
    earliest = str(exc.value).rsplit("the earliest start that works is ", 1)[1]
    build_plan(request(text(earliest)), Options())
    with pytest.raises(InfeasibleError) as exc:
        build_plan(request(text(_one_second_before(earliest))), Options())
    assert exc.value.quantity == "time"
    assert str(exc.value).endswith(f"the earliest start that works is {earliest}")


def test_too_little_time_exit_code(tmp_path):
    obs = (track("a", "05h34m31.94s", "+22d00m52.2s", "2026-12-13T16:00:00Z") +
           track("b", "05h35m17.3s", "-05d23m28s", "2026-12-13T16:02:30Z"))
    path = tmp_path / "r.yaml"
    # (for a rigid cabin: the exit code does not depend on what sets the switch's time)
    path.write_text(HEAD + "vibration: off\nobservations:\n" + obs)
    from click.testing import CliRunner

    from fastplan_cli.cli import main
    r = CliRunner().invoke(main, ["plan", str(path), "-o", str(tmp_path / "o.mcap")])
    assert r.exit_code == 1 and "the earliest start that works is" in r.stderr
    assert not (tmp_path / "o.mcap").exists()


@pytest.mark.parametrize("start_from,first", [
    ("park", "switch_line"), ("{az: 180 deg, za: 20 deg}", "switch_focal"),
    ("{x: 30 m, y: 0 m, z: -140 m}", "switch_line")])
def test_start_from(start_from, first):
    req = request(HEAD + f"start_from: {start_from}\nobservations:\n" +
                  track("crab", "05h34m31.94s", "+22d00m52.2s", "2026-12-13T16:00:00Z"))
    plan, res = build_plan(req, Options())
    assert plan.segments[0].kind == first
    p0 = states(plan.segments[0], np.array([plan.start_ns])).p[0]
    if start_from == "park":
        np.testing.assert_allclose(p0, res.config.park, atol=1e-12)
    if "x:" in start_from:
        np.testing.assert_allclose(p0, [30, 0, -140], atol=1e-12)
        # The line leads radially onto the focal surface.
        line = plan.segments[0]
        end = states(line, np.array([line.end_ns])).p[0]
        assert abs(np.linalg.norm(end) - R) < 1e-9
        assert np.linalg.norm(np.cross(end, p0)) < 1e-6


def test_park_waits_for_its_start():
    req = request(HEAD + "observations:\n" +
                  track("crab", "05h34m31.94s", "+22d00m52.2s", "2026-12-13T16:00:00Z") +
                  "  - name: park\n    mode: park\n    start: 2026-12-13T16:30:00Z\n")
    plan, res = build_plan(req, Options())
    kinds = [s.kind for s in plan.segments]
    assert kinds[-4:] == ["hold", "switch_focal", "switch_line", "hold"]
    focal = plan.segments[-3]
    assert focal.start_ns == 1797179400 * NS
    end = states(plan.segments[-1], np.array([plan.end_ns])).p[0]
    np.testing.assert_allclose(end, res.config.park, atol=1e-9)


def test_chained_nights(example_plan, example_data):
    """The second night starts, at rest, where the first ended."""
    from fastplan_cli.output.reader import read_end_state
    p1, m1, v1, t1 = read_end_state(example_plan("night-2026-12-13"))
    second = example_data("night-2026-12-14")
    t0, first = second.topics["/feed"][0]
    pos = np.array([first["position"][k] for k in "xyz"])
    np.testing.assert_allclose(pos, p1, atol=1e-12)
    assert v1 == 0.0 and t0 >= t1
    assert json.loads(second.metadata["fastplan"]["start_state"])["t_ns"] == t1


def test_chaining_from_a_missing_plan_is_a_request_error(tmp_path):
    req = request(HEAD + "start_from: {plan: nope.mcap}\nobservations:\n" +
                  track("crab", "05h34m31.94s", "+22d00m52.2s", "2026-12-13T16:00:00Z"),
                  tmp=tmp_path)
    with pytest.raises(RequestError) as exc:
        build_plan(req, Options())
    assert exc.value.problems[0].format() == (
        f"error: {tmp_path / 'r.yaml'}:3:13: start_from: cannot use the earlier plan: "
        f"{tmp_path / 'nope.mcap'}: cannot read plan: No such file or directory; name a "
        "fastplan MCAP file that ends at rest")


def _crab_window():
    """The window of 2026-12-13 in which the Crab is within the zenith-angle limit (ns)."""
    from fastplan_cli.plan import planner
    from fastplan_cli.sky import astrometry as A
    req = request(HEAD + "observations:\n" + track("crab", "05h34m31.94s", "+22d00m52.2s",
                                                   "2026-12-13T16:00:00Z"))
    res = planner.resolve(req, Options())
    eop = planner.earth_orientation(req, res, req.observations[0].start_ns)
    day = 1797120000 * NS
    target = A.Target(req.observations[0].target.ra, req.observations[0].target.dec)
    (w,) = A.windows_within(target, day, day + 86400 * NS, res.site, eop, res.atmosphere,
                            res.config.max_zenith_angle)
    return w


@pytest.mark.parametrize("edge", ["start", "termination"])
def test_start_and_termination_stay_within_the_zenith_limit(edge):
    """A track that stays within 40 deg but whose start (termination) segment, which runs on
    along its path, would pass it: refused with enough digits and what would work, and the
    advice works."""
    from fastplan_cli.units import utc
    rise, set_ = _crab_window()
    if edge == "termination":
        start, dur = set_ - int(300.6 * NS), 300
    else:
        start, dur = rise + int(0.6 * NS), 300

    def text(start_ns, duration_s):
        # For a rigid cabin: the advice's whole seconds are those of the rigid ramps.
        return HEAD + "vibration: off\nobservations:\n" + track("crab", "05h34m31.94s", "+22d00m52.2s",
                                                utc(start_ns, exact=True), f"{duration_s} s")

    with pytest.raises(InfeasibleError) as exc:
        build_plan(request(text(start, dur)), Options())
    msg = str(exc.value)
    assert f"its {edge} segment runs along its path for " in msg
    assert "reaches zenith angle 40.0" in msg and "beyond the 40 deg limit" in msg
    advice = "start it at least 1 s later" if edge == "start" else "end it at least 1 s earlier"
    assert advice in msg, msg
    if edge == "start":
        build_plan(request(text(start + NS, dur - 1)), Options())
    else:
        build_plan(request(text(start, dur - 1)), Options())


def test_a_value_just_beyond_its_limit_shows_enough_digits():
    from fastplan_cli.plan.checks import Violation
    from fastplan_cli.units import beyond
    assert beyond(40.00004, 40.0) == ("40.00004", "40")
    assert beyond(45.3712, 40.0, 4) == ("45.37", "40")
    v = Violation(0, "crab", "termination", "feed", "zenith angle", math.radians(40.00004),
                  math.radians(40.0), "deg", 180 / math.pi)
    assert v.message().endswith("the feed zenith angle is 40.00004 deg, beyond its limit of "
                                "40 deg")
