"""Fuzzing with hypothesis, and the invariant checker itself.

- Random mutations of a valid request never end in an unhandled exception: the CLI exits 0, 1
  or 2 (never 3), with clean one-line messages and no traceback.
- Random valid requests (short tracks near the meridian, 1-2 Hz) either plan, and the plan
  passes :func:`invariants.check_plan`, or are refused as infeasible with a message.
- The checker catches violations planted in a good plan.
- Seeded random valid requests in every mode (schedules, every kind of start) plan and pass
  the checker sample by sample, read from the file alone; the request of issue 21 (a
  transition whose motion outlasted its slot) among them.

Plans are kept short (minutes of sky at 1-2 Hz); ``HYPOTHESIS_PROFILE=full`` runs many more.
They are planned for a rigid cabin (``vibration: off``), where shaping would cost each plan a
few seconds of search, but for one run of the random schedules with the vibration model
(test_random_shaped_requests_plan_soundly: about 18 s for six, against 10 s rigid); shaped
plans also pass the same checker in tests/test_golden.py (every example),
tests/test_vibration.py and tests/test_vibration_sim.py.
"""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fastplan_cli.cli import main
from invariants import check_plan
from planio import read_plan

BASE = ("version: 1\nvibration: off\nrate: 1 Hz\natmosphere: {pressure: 887 hPa, temperature: 15 degC, "
        "humidity: 0.8}\nobservations:\n"
        "  - name: crab\n    mode: track\n"
        "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
        "    start: 2026-12-13T16:50:00Z\n    duration: 1 min\n    rotation: 10 deg\n"
        "  - name: b0329\n    mode: track\n"
        "    target: {ra: 03:32:59.37, dec: +54:34:43.6}\n"
        "    start: 2026-12-13T17:00:00Z\n    duration: 1 min\n")

N = settings.default.max_examples    # 200 in the ci profile, 10 000 in full
FUZZ = settings(max_examples=max(10, N // 5), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
PLANS = settings(max_examples=max(6, N // 25), deadline=None,
                 suppress_health_check=[HealthCheck.too_slow,
                                        HealthCheck.function_scoped_fixture])


def run(text: bytes | str, directory: Path):
    if isinstance(text, str):
        text = text.encode("utf-8", "surrogatepass")
    req, out = directory / "r.yaml", directory / "p.mcap"
    req.write_bytes(text)
    if out.exists():
        out.unlink()
    return CliRunner().invoke(main, ["plan", str(req), "-o", str(out), "-q"]), out


def assert_clean(result):
    assert result.exit_code in (0, 1, 2), result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    if result.exit_code:
        lines = result.stderr.splitlines()
        assert lines and all(line.startswith("error: ") for line in lines), result.stderr


NASTY = ["", "~", "null", "[]", "{}", "0", "-0", "1e999", ".nan", "-.inf", "yes", "0x1F",
         "0o17", "1_000", "20:00", "12:30:45", "2026-12-13", "2026-12-13T16:00:00",
         "2026-02-30T00:00:00Z", "2026-12-31T23:59:60Z", "\"\"", "'x'", "&a 1", "*a",
         "!!python/name:os.system", "!tag x", "0 s", "-1 s", "1e-9 s", "999999 h", "10",
         "3 Hz", "0 Hz", "1e308 Hz", "nan Hz", "95 deg", "-91 deg", "25h", "24:00:00",
         "20 arcmin", "15 arcsec/s", "0.5 Hz", "0.001 kHz", "\u00e9", "\x00", "\x07", "\t",
         "{a: 1, a: 2}", "[1, [2, [3]]]", "park", "otf", "track", "TrackingWithAngle",
         "'05h34m31.94s'", "+90 deg", "1 ns", "1 ms", "1e6 mm", "-1e-300 deg"]


@st.composite
def mutated(draw):
    lines = BASE.split("\n")
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "value", "char", "insert",
                                   "indent", "truncate"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            k = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[k] = lines[k], lines[i]
        elif op == "value" and ":" in lines[i]:
            key = lines[i].split(":", 1)[0]
            lines[i] = f"{key}: {draw(st.sampled_from(NASTY))}"
        elif op == "char" and lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            c = draw(st.characters(codec="utf-8", exclude_categories=("Cs",)))
            lines[i] = lines[i][:k] + c + lines[i][k + 1:]
        elif op == "insert":
            lines.insert(i, draw(st.text(max_size=30)))
        elif op == "indent":
            lines[i] = draw(st.sampled_from(["", " ", "  ", "\t", "      "])) + lines[i].lstrip()
        elif op == "truncate":
            text = "\n".join(lines)
            k = draw(st.integers(0, len(text)))
            lines = text[:k].split("\n")
    return "\n".join(lines)


@FUZZ
@given(text=mutated())
def test_mutated_requests_never_crash(text, tmp_path):
    result, out = run(text, tmp_path)
    assert_clean(result)
    if result.exit_code:
        assert not out.exists()
    else:
        assert check_plan(out) == []


@FUZZ
@given(data=st.binary(max_size=300))
def test_random_bytes_never_crash(data, tmp_path):
    result, out = run(data, tmp_path)
    assert_clean(result)


SITE_LON_DEG = 106.856594
DAY_JD = 2461387.5              # 2026-12-13T00:00:00 UTC


def _lst_hours(jd: float) -> float:
    gmst_deg = 280.46061837 + 360.98564736629 * (jd - 2451545.0)
    return ((gmst_deg + SITE_LON_DEG) / 15.0) % 24.0


@st.composite
def valid_request(draw):
    """One to three short tracks of sources within about two hours of the meridian."""
    n = draw(st.integers(1, 3))
    rate = draw(st.sampled_from(["1 Hz", "2 Hz"]))
    t = draw(st.integers(0, 86400 - 4 * 3600))
    obs = []
    for i in range(n):
        ha = draw(st.floats(-2.0, 2.0))
        dec = draw(st.floats(-14.0, 65.0))
        ra_h = (_lst_hours(DAY_JD + t / 86400) - ha) % 24.0
        duration = draw(st.integers(10, 180))
        hh, mm, ss = t // 3600, t // 60 % 60, t % 60
        obs.append(f"  - name: s{i}\n    mode: track\n"
                   f"    target: {{ra: {ra_h * 15:.6f} deg, dec: {dec:.6f} deg}}\n"
                   f"    start: 2026-12-13T{hh:02d}:{mm:02d}:{ss:02d}Z\n"
                   f"    duration: {duration} s\n"
                   + (f"    rotation: {draw(st.integers(-60, 60))} deg\n"
                      if draw(st.booleans()) else ""))
        t += duration + draw(st.integers(0, 1200))
    return f"version: 1\nvibration: off\nrate: {rate}\nobservations:\n" + "".join(obs)


@PLANS
@given(text=valid_request())
def test_valid_requests_plan_soundly_or_say_why_not(text, tmp_path):
    result, out = run(text, tmp_path)
    assert_clean(result)
    assert result.exit_code != 2, result.stderr
    if result.exit_code == 1:
        assert result.stderr.startswith("error: infeasible: ") and not out.exists()
        assert len(result.stderr.splitlines()) == 1
        return
    assert check_plan(out) == []


# ------------------------------------------------------------------------------------------
# The checker catches planted violations


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    result, out = run(BASE, d)
    assert result.exit_code == 0, result.output
    return read_plan(out)


def test_good_plan_passes(good):
    assert check_plan(good) == []
    kinds = {m["kind"] for _, m in good.topics["/segments"]}
    assert "observe" in kinds and len(kinds) > 2


def _plant(good, topic, fn):
    plan = copy.deepcopy(good)
    msgs = plan.topics[topic]
    observe = [i for i, (_, m) in enumerate(plan.topics["/feed"]) if m["segment"] == "observe"]
    fn(msgs, observe[len(observe) // 2])
    return check_plan(plan)


def _scale(msg, key, factor):
    if isinstance(msg[key], dict):
        msg[key] = {k: x * factor for k, x in msg[key].items()}
    elif isinstance(msg[key], list):
        msg[key] = [x * factor for x in msg[key]]
    else:
        msg[key] *= factor


@pytest.mark.parametrize("topic,plant,expected", [
    ("/feed", lambda m, i: m[i][1]["position"].update(x=m[i][1]["position"]["x"] + 1e-2),
     ["FK closure: feed position", "continuity: velocity vs finite differences"]),
    ("/feed", lambda m, i: _scale(m[i][1], "velocity", 100.0),
     ["feed speed", "continuity: velocity vs finite differences"]),
    ("/feed", lambda m, i: m[i][1]["acceleration"].update(z=0.02),
     ["feed acceleration", "continuity: acceleration step"]),
    ("/feed", lambda m, i: m[i][1]["jerk"].update(z=1.0), ["feed jerk"]),
    ("/feed", lambda m, i: m[i][1].update(zenith_angle=math.radians(41)),
     ["zenith angle (reported)"]),
    ("/feed", lambda m, i: m[i][1].update(segment="switch_line"), ["segments: sample at"]),
    ("/feed", lambda m, i: m[i][1].update(ra=None), ["feed: ra/dec"]),
    # With the A-B limits sized for back-illumination (jerk 0.05 deg/s^3) a 1e-4 rad step is
    # below what the central difference of the rate may be off (J h^2/6 at 1 Hz), and above
    # what the corrected trapezoid of the rate allows (J h^3/(18 sqrt 3)).
    ("/ab_rotator", lambda m, i: m[i][1].update(theta_a=m[i][1]["theta_a"] + 1e-4),
     ["FK closure: feed position", "A-B axis A position vs the corrected trapezoid"]),
    ("/ab_rotator", lambda m, i: m[i][1].update(rate_b=1.0), ["A-B axis B rate"]),
    ("/ab_rotator", lambda m, i: m[i][1].update(accel_a=m[i][1]["accel_a"] + 1e-3),
     ["A-B axis A jerk (finite differences"]),
    ("/multibeam", lambda m, i: m[i][1].update(angle=math.radians(95)), ["multibeam angle"]),
    ("/cable_robot", lambda m, i: m[i][1]["cable_lengths"].__setitem__(2, 1.0),
     ["FK closure: cable lengths"]),
    ("/cable_robot", lambda m, i: m[i][1].update(cabin_tilt=m[i][1]["cabin_tilt"] + 5e-3),
     ["cabin angular rate", "FK closure: feed position"]),
    ("/multibeam", lambda m, i: m.__setitem__(i, (m[i][0] + 1, m[i][1])),
     ["grid: /multibeam instants differ"]),
    ("/segments", lambda m, i: m[1][1].update(start_ns=m[1][1]["start_ns"] + 1),
     ["segments: "]),
])
def test_checker_catches_planted_violations(good, topic, plant, expected):
    found = _plant(good, topic, plant)
    for what in expected:
        assert any(line.startswith(what) for line in found), (what, found)


def test_checker_on_a_dropped_sample(good):
    plan = copy.deepcopy(good)
    for topic in ("/feed", "/cable_robot", "/ab_rotator", "/multibeam"):
        del plan.topics[topic][5]
    found = check_plan(plan)
    assert any(line.startswith("grid: gaps or repeats") for line in found), found


def test_checker_scales_with_the_limits(good):
    """Tightening the config's limits in the attachment turns a sound plan into violations
    that name the mechanism and quantity."""
    import json
    plan = copy.deepcopy(good)
    cfg = json.loads(plan.attachments["config.json"].data)
    cfg["limits"]["feed"]["observe"]["speed"] = 1e-3
    cfg["max_zenith_angle"] = math.radians(1)

    class A:
        data = json.dumps(cfg).encode()
    plan.attachments["config.json"] = A()
    found = check_plan(plan)
    assert any(line.startswith("feed speed") for line in found)
    assert any(line.startswith("zenith angle (reported)") for line in found)
    assert np.isfinite(len(found))


# ------------------------------------------------------------------------------------------
# Seeded random valid requests in every mode, checked sample by sample from the file

FUZZ_SEED = int(os.environ.get("FASTPLAN_FUZZ_SEED", "21"))
FUZZ_PLANS = int(os.environ.get("FASTPLAN_FUZZ_PLANS", "6"))
PRIMARY = ["otf ra zigzag", "track", "onoff", "otf dec raster", "drift", "basketweave",
           "otf ra raster", "drift position", "onoff absolute", "otf dec zigzag"]
START_FROM = ["park", "azza", "xyz", "plan"]


def _when(t: float) -> str:
    """ISO text of ``t`` s after DAY_JD (2026-12-13T00:00:00Z)."""
    import datetime as dt
    base = dt.datetime(2026, 12, 13, tzinfo=dt.timezone.utc)
    return (base + dt.timedelta(seconds=round(t))).strftime("%Y-%m-%dT%H:%M:%SZ")


def _target(rng, t: float) -> tuple[str, float, float]:
    """A source within an hour of the meridian at ``t`` and within about 31 deg of the
    zenith (site latitude 25.65 deg), as request text, with its ra and dec (deg)."""
    ha = rng.uniform(-1.0, 1.0)
    dec = rng.uniform(-5.0, 56.0)
    ra = ((_lst_hours(DAY_JD + t / 86400) - ha) % 24.0) * 15
    return f"{{ra: {ra:.5f} deg, dec: {dec:.5f} deg}}", ra, dec


def _scan(rng, direction: str | None, pattern: str) -> tuple[str, float]:
    speed = rng.uniform(10.0, 40.0)
    length = rng.uniform(2.0, 6.0)
    rows = 2 if direction else 1        # few transitions: each costs tens of motion solves
    text = (f"{{{'' if direction is None else f'direction: {direction}, '}speed: {speed:.1f} "
            f"arcsec/s, length: {length:.2f} arcmin, rows: {rows}, spacing: "
            f"{rng.uniform(0.5, 3.0):.2f} arcmin, pattern: {pattern}}}")
    return text, rows * length * 60 / speed + (rows - 1) * 60


def _observation(rng, kind: str, name: str, t: float) -> tuple[str, float]:
    """Request text of one observation of ``kind`` starting at ``t``, and a generous estimate
    of how long it lasts (s)."""
    target, ra, dec = _target(rng, t)
    head = f"  - name: {name}\n"
    rot = f"    rotation: {rng.uniform(-60, 60):.1f} deg\n" if rng.random() < 0.5 else ""
    mode = kind.split()[0]
    if mode == "park":
        return head + "    mode: park\n" + (f"    start: {_when(t)}\n" if rng.random() < 0.5
                                            else ""), 400.0
    text = head + f"    mode: {mode}\n"
    if kind == "drift position":
        text += (f"    position: {{az: {rng.uniform(0, 360):.2f} deg, za: "
                 f"{rng.uniform(0, 35):.2f} deg}}\n")
    else:
        text += f"    target: {target}\n"
    text += f"    start: {_when(t)}\n"
    if mode in ("track", "drift"):
        d = float(rng.integers(20, 90))
        return text + f"    duration: {d:.0f} s\n" + rot, d
    if mode == "onoff":
        if kind == "onoff absolute":
            off = (f"{{ra: {ra + rng.uniform(-1, 1) / np.cos(np.radians(dec)):.5f} deg, dec: "
                   f"{dec + rng.uniform(-1, 1):.5f} deg}}")
        else:
            off = (f"{{ra_offset: {rng.choice([-1, 1]) * rng.uniform(5, 60):.1f} arcmin, "
                   f"dec_offset: {rng.uniform(-60, 60):.1f} arcmin}}")
        on, off_s = rng.integers(10, 30), rng.integers(10, 30)
        cycles = 1
        return (text + f"    off: {off}\n    on_time: {on} s\n    off_time: {off_s} s\n"
                f"    cycles: {cycles}\n" + rot), cycles * (on + off_s) + (2 * cycles - 1) * 60.0
    if mode == "basketweave":
        scan, d = _scan(rng, None, str(rng.choice(["zigzag", "raster"])))
        return text + f"    scan: {scan}\n" + rot, 2 * d + 120
    _, direction, pattern = kind.split()
    scan, d = _scan(rng, direction, pattern)
    return text + f"    scan: {scan}\n" + rot, d


def random_schedules(seed: int, count: int):
    """``count`` request texts: request i observes PRIMARY[i] first, then up to two tracks,
    drifts or parks, starting from START_FROM[i] (``plan``: the previous request's plan, so
    the requests are planned in order). Maps have two rows (a basketweave one in each
    direction) and on/offs one cycle: each transition or change costs tens of motion solves,
    about a second. The first six cover both map directions and patterns, every mode and
    every kind of start."""
    rng = np.random.default_rng(seed)
    t = float(rng.uniform(0, 86400 - 6 * 3600))
    out = []
    for i in range(count):
        lines = [f"version: 1\nvibration: off\nrate: {rng.choice(['1 Hz', '2 Hz'])}\n"]
        if rng.random() < 0.3:
            lines.append("atmosphere: none\n")
        if rng.random() < 0.5:
            lines.append(f"dut1: {rng.uniform(-0.5, 0.5):.4f} s\npolar_motion: {{x: "
                         f"{rng.uniform(0, 0.3):.4f} arcsec, y: {rng.uniform(0, 0.5):.4f} arcsec}}\n")
        start = START_FROM[i % len(START_FROM)] if i else "park"
        if start == "azza":
            lines.append(f"start_from: {{az: {rng.uniform(0, 360):.1f} deg, za: "
                         f"{rng.uniform(0, 40):.1f} deg}}\n")
        elif start == "xyz":
            s = rng.normal(size=3)
            s[2] = -abs(s[2]) - 2.0
            # (within the 40 deg cap: a start beyond it is a request error, exit 2)
            h = math.tan(math.radians(39.0)) * abs(s[2])
            if math.hypot(s[0], s[1]) > h:
                s[:2] *= h / math.hypot(s[0], s[1])
            p = s / np.linalg.norm(s) * rng.uniform(152.0, 165.0)
            lines.append(f"start_from: {{x: {p[0]:.3f} m, y: {p[1]:.3f} m, z: {p[2]:.3f} m}}\n")
        elif start == "plan":
            lines.append(f"start_from: {{plan: r{i - 1}.mcap}}\n")
        lines.append("observations:\n")
        kinds = [PRIMARY[i % len(PRIMARY)]]
        kinds += list(rng.choice(["track", "drift", "drift position", "park"],
                                 int(rng.integers(0, 3))))
        if i == 1:
            kinds.append("park")
        t += 600.0
        for k, kind in enumerate(kinds):
            text, d = _observation(rng, kind, f"o{k}-{kind.replace(' ', '-')}", t)
            lines.append(text)
            t += d + float(rng.uniform(300, 500))
        out.append("".join(lines))
    return out


def test_random_schedules_cover_every_mode_and_start():
    texts = random_schedules(FUZZ_SEED, 6)
    joined = "\n".join(texts)
    for mode in ("track", "otf", "drift", "onoff", "basketweave", "park"):
        assert f"mode: {mode}\n" in joined, mode
    for key in ("direction: ra", "direction: dec", "pattern: zigzag", "pattern: raster",
                "ra_offset", "start_from: {az", "start_from: {x", "start_from: {plan",
                "rotation:"):
        assert key in joined, key
    assert random_schedules(FUZZ_SEED, 3) == texts[:3]        # seeded
    more = "\n".join(random_schedules(FUZZ_SEED, 10))
    assert "position: {" in more and "off: {ra:" in more


def _plan_and_check(text: str, directory: Path, name: str) -> list[str]:
    """Plan ``text`` as ``name``.yaml in ``directory``: what is wrong with the outcome (a
    crash, a bad refusal, or a plan that fails the independent checker)."""
    req, out = directory / f"{name}.yaml", directory / f"{name}.mcap"
    req.write_text(text)
    result = CliRunner().invoke(main, ["plan", str(req), "-o", str(out), "-q"])
    if result.exit_code == 1:
        lines = result.stderr.splitlines()
        ok = len(lines) == 1 and lines[0].startswith("error: infeasible: ") and not out.exists()
        # The output check's continuity refusals are the planner's own discontinuities.
        ok = ok and "to the next sample" not in lines[0]
        return [] if ok else [f"exit 1 with {result.stderr!r}"]
    if result.exit_code != 0:
        return [f"exit {result.exit_code}: {result.output}"]
    return check_plan(out)


def test_random_valid_requests_plan_soundly(tmp_path):
    """Random valid requests (every mode, schedules of up to three observations, every kind of
    start) plan at 1-2 Hz and pass the independent checker, or are refused in one line;
    never a crash (``FASTPLAN_FUZZ_SEED``, ``FASTPLAN_FUZZ_PLANS`` run others)."""
    failures, planned = [], 0
    for i, text in enumerate(random_schedules(FUZZ_SEED, FUZZ_PLANS)):
        problems = _plan_and_check(text, tmp_path, f"r{i}")
        planned += (tmp_path / f"r{i}.mcap").exists()
        if problems:
            failures.append(f"request {i}:\n{text}" + "\n".join(problems[:5]))
    assert not failures, "\n\n".join(failures)
    assert planned >= FUZZ_PLANS // 2          # most of them are feasible


def test_random_shaped_requests_plan_soundly(tmp_path):
    """The same random schedules planned with the config's vibration model (shaped starts,
    switches across the back-illumination ramp slowed where they cross it, changes that reuse
    an alike one's solution, the searches that stop early): they pass the independent checker
    too, or are refused in one line. Six of them (about 20 s)."""
    failures, planned = [], 0
    for i, text in enumerate(random_schedules(FUZZ_SEED, FUZZ_PLANS)):
        text = text.replace("vibration: off\n", "")
        problems = _plan_and_check(text, tmp_path, f"r{i}")
        planned += (tmp_path / f"r{i}.mcap").exists()
        if problems:
            failures.append(f"request {i}:\n{text}" + "\n".join(problems[:5]))
    assert not failures, "\n\n".join(failures)
    assert planned >= FUZZ_PLANS // 2


ISSUE_21 = """version: 1
vibration: off
rate: 1 Hz
dut1: -0.3938 s
polar_motion: {x: 0.0503 arcsec, y: 0.1663 arcsec}
atmosphere: none
start_from: {az: 0 deg, za: 20 deg}
observations:
  - name: o3-basketweave
    mode: basketweave
    target: {ra: 161.66344 deg, dec: 41.39066 deg}
    start: "2027-12-29T22:10:55Z"
    scan: {speed: 29.3 arcsec/s, length: 37 arcmin, rows: 3, spacing: 1 arcmin}
"""


def test_issue_21_transition_fits_its_slot(tmp_path):
    """The basketweave of issue 21: its last Dec-map transition's profile outlasted its slot
    (5.89 s in 5.29 s), a 14.6 mm jump of the feed at the next row."""
    assert _plan_and_check(ISSUE_21, tmp_path, "issue21") == []
    plan = read_plan(tmp_path / "issue21.mcap")
    segs = [m for _, m in plan.topics["/segments"] if m["kind"] == "transition"]
    info = json.loads(plan.metadata["fastplan"]["segments_info"])
    assert len(segs) == 5
    for seg, inf in zip(segs, [x for x in info if x["kind"] == "transition"]):
        assert abs(seg["duration_s"] - inf["duration_s"]) <= 1e-9
