"""Fuzzing with hypothesis, and the invariant checker itself.

- Random mutations of a valid request never end in an unhandled exception: the CLI exits 0, 1
  or 2 (never 3), with clean one-line messages and no traceback.
- Random valid requests (short tracks near the meridian, 1-2 Hz) either plan, and the plan
  passes :func:`invariants.check_plan`, or are refused as infeasible with a message.
- The checker catches violations planted in a good plan.

Plans are kept short (minutes of sky at 1-2 Hz); ``HYPOTHESIS_PROFILE=full`` runs many more.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fastplan_cli.cli import main
from invariants import check_plan
from planio import read_plan

BASE = ("version: 1\nrate: 1 Hz\natmosphere: {pressure: 887 hPa, temperature: 15 degC, "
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
    return f"version: 1\nrate: {rate}\nobservations:\n" + "".join(obs)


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
    ("/ab_rotator", lambda m, i: m[i][1].update(theta_a=m[i][1]["theta_a"] + 1e-4),
     ["FK closure: feed position", "A-B axis A rate vs finite differences"]),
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
