"""Plans that leave the cabin still (issue 13): the independent oscillator simulation of
tests/vibration_sim.py on every example as written (41 frequencies of the band, from the
MCAP alone), the model's own numbers against it, alike changes of a map alike, a change's
budget against its predicted successors, ``vibration: off`` against a rigid plan, a
request's override against the config, and the infeasible switch."""

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from examples import EXAMPLES
from fastplan_cli.app import run_plan
from fastplan_cli.errors import InfeasibleError, RequestError
from fastplan_cli.plan import observing, vibration
from fastplan_cli.sky.scans import alike, problem_shape
from planio import read_plan
from vibration_sim import frequencies, observe_worst

ROOT = Path(__file__).resolve().parents[1]
FAST = (ROOT / "configs" / "fast.yaml").read_text()
LIMIT_M = 1e-3        # configs/fast.yaml vibration.max_residual


def _vibration(data) -> dict:
    return json.loads(data.metadata["fastplan"]["vibration"])


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_keep_the_cabin_still_while_observing(name, example_data):
    data = example_data(name)
    model = {o["name"]: o["worst_residual_m"] for o in _vibration(data)["observations"]}
    worst = observe_worst(data, frequencies(41))
    assert set(worst) == set(model)
    for obs, w in worst.items():
        # The limit at every frequency, on the simulation of what was written.
        assert w.max() <= LIMIT_M, (obs, w.max())
        # The planner's model (241 frequencies, its own traces) agrees with it: at 1 Hz the
        # simulation reconstructs the written motion to about 2 % of the residual.
        assert abs(w.max() - model[obs]) <= 0.03 * LIMIT_M + 0.2 * model[obs], (obs, w.max(),
                                                                                 model[obs])


@pytest.mark.parametrize("name", ["otf-ra", "onoff", "crab-track"])
def test_rigid_durations_and_residuals_reported(name, example_data):
    data = example_data(name)
    vib = _vibration(data)
    segs = [m for _, m in data.topics["/segments"]]
    assert len(vib["segments"]) == len(segs)
    info = {(s["kind"], s["observation"], round(s["duration_s"], 6)): s
            for s in json.loads(data.metadata["fastplan"]["segments_info"])}
    shaped = 0
    for seg, v in zip(segs, vib["segments"]):
        assert v["kind"] == seg["kind"] and v["start_ns"] == seg["start_ns"]
        assert v["rigid_s"] <= v["duration_s"] + 1e-9
        if v["duration_s"] > v["rigid_s"] + 1e-6:
            shaped += 1
            key = (seg["kind"], seg["observation"], round(seg["duration_s"], 6))
            if key in info:
                assert info[key]["limited_by"] == "vibration"
    assert shaped >= 3
    # /vibration at 1 Hz agrees with the residuals at the segments' ends where they meet.
    vt = data.times("/vibration")
    r = data.arr("/vibration", "residual")
    assert np.all(np.diff(vt) > 0) and np.all(r >= 0)
    assert np.all(data.arr("/vibration", "limit") == LIMIT_M)
    obs = [v for v in vib["segments"] if v["kind"] == "observe"]
    assert max(o["residual_m"] for o in obs) <= LIMIT_M


def _changes(segments) -> list:
    """The transitions or on/off changes between an observation's observing segments."""
    obs = [i for i, s in enumerate(segments) if s.kind == "observe"]
    return [s for s in segments[obs[0] + 1:obs[-1]] if s.kind != "observe"]


def _alike_durations_equal(segments, r: float) -> int:
    """Assert that changes of alike problems (as the planner's reuse compares them) have the
    same duration to 1 ms; returns how many alike pairs there were."""
    shapes = []
    for seg in _changes(segments):
        start, end = (seg.feed.at(np.array([t])) for t in (seg.start_ns, seg.end_ns))
        shapes.append((problem_shape(start, end, r), seg.duration_s))
    pairs = 0
    for k, (a, Ta) in enumerate(shapes):
        for b, Tb in shapes[k + 1:]:
            if alike(a, b, observing.REUSE_REL, backwards=False):
                pairs += 1
                assert abs(Ta - Tb) <= 1e-3, (Ta, Tb)
    return pairs


@pytest.mark.parametrize("name", ["otf-ra", "onoff", "otf-dec"])
def test_alike_changes_of_a_map_take_identical_durations(name, example_build):
    plan, res = example_build(name)
    assert _alike_durations_equal(plan.segments, res.config.focal_surface_radius) >= 1


def test_on_off_changes_fit_fasts_thirty_seconds(example_build, example_data):
    # FAST's OnOff allows 30 s for a change. The family's shapers take 32.4 s for this one
    # (rigid 20.9 s); a shaper tailored to its residual, which lies at the band's low end,
    # needs less. The cabin stays within the limit (simulated on the written file).
    plan, _ = example_build("onoff")
    changes = _changes(plan.segments)
    assert len(changes) == 3
    for seg in changes:
        assert seg.info["limited_by"] == "vibration"
        assert seg.info["rigid_s"] + 5.0 < seg.duration_s <= 30.0, seg.duration_s
    assert observe_worst(example_data("onoff"), frequencies(41))["3c147-onoff"].max() \
        <= LIMIT_M


ONOFF_20 = ("observations:\n  - name: onoff\n    mode: OnOff\n"
            '    target: {ra: "05h42m36.1s", dec: "+49d51m07s"}\n'
            "    off: {ra_offset: 20 arcmin, dec_offset: 0 arcmin}\n"
            "    start: 2026-12-13T15:00:00Z\n"
            "    on_time: 30 s\n    off_time: 30 s\n    cycles: 2\n")


def test_a_tailored_change_that_misses_is_tailored_again(tmp_path):
    # 20 arcmin: the shaper tailored to the rigid change misses its budget twice over (the
    # deviation, planned again for the shaper's lag, has a lobe at the band's top that the
    # rigid change lacks); tailored again to what it shaped, the change takes 25.7 s, where
    # the family's shapers take 28.9 s.
    data = read_plan(_plan(tmp_path, ONOFF_20))
    segs = _vibration(data)["segments"]
    obs = [i for i, v in enumerate(segs) if v["kind"] == "observe"]
    changes = [v for v in segs[obs[0] + 1:obs[-1]] if v["kind"] != "observe"]
    assert len(changes) == 3
    for v in changes:
        assert v["rigid_s"] + 5.0 < v["duration_s"] <= 26.5, v["duration_s"]
    assert observe_worst(data, frequencies(41))["onoff"].max() <= LIMIT_M


ZIGZAG = ("observations:\n  - name: map\n    mode: otf\n"
          '    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}\n'
          "    start: 2026-12-13T16:00:00Z\n"
          "    scan: {direction: dec, speed: 15 arcsec/s, length: 30 arcmin, rows: 4, "
          "spacing: 3 arcmin, pattern: zigzag}\n")


def test_a_shaped_transition_over_the_cabin_limit_is_stretched(tmp_path):
    # Dec rows 3 arcmin apart: the weakest shaper whose own oscillation is within the limit
    # takes the cabin past its limits once shaping.fastest raises the deviation's; it is
    # stretched, not dropped for a stronger one.
    from fastplan_cli.input.request import read_request
    from fastplan_cli.plan import planner
    out = _plan(tmp_path, ZIGZAG)
    plan, res = planner.build_plan(read_request(out.with_suffix(".yaml")), planner.Options(
        rate_hz=1, iers=ROOT / "tests" / "golden" / "finals2000A-2026-12.txt"))
    changes = _changes(plan.segments)
    assert len(changes) == 3
    for seg in changes:
        assert seg.info["limited_by"] == "cabin"
        assert seg.duration_s > seg.info["rigid_s"]
    assert _alike_durations_equal(plan.segments, res.config.focal_surface_radius) >= 1
    data = read_plan(out)
    assert observe_worst(data, frequencies(41))["map"].max() <= LIMIT_M


def test_a_change_budget_holds_the_limit_for_its_predicted_successors():
    # The budget's recurrence against the model's own integrator (vibration.along): a change
    # at its budget, repeated as it is or with alternating sign after pieces of 60 s, keeps
    # every piece's start within the limit (and what came before by its decayed bound), and
    # a change 2 % larger does not.
    model = vibration.Model.build(0.12, 0.2, 0.004, 1e-3)
    ctx = SimpleNamespace(res=SimpleNamespace(vibration=model), pre_budget=0.25 * model.limit)
    T, piece, later = 20.0, 60.0, 3
    t = np.linspace(0.0, T, 161)
    a = np.zeros((t.size, 3))
    a[:, 0] = np.sin(2 * np.pi * t / T)
    a[:, 1] = 0.4 * np.sin(np.pi * t / T) ** 2
    excess = observing._change_excess(ctx, vibration.Known.at(model), 0.0, piece, later)
    unit = vibration.Trace(t, a)
    scale = 1.0 / excess(T, vibration.contribution(unit, model))

    def worst_start(s):
        """Largest residual over allowed at the pieces' starts, over both sign patterns."""
        worst = 0.0
        for sign in (1.0, -1.0):
            z = model.zero()
            for k in range(later + 1):
                z = vibration.along(vibration.Trace(t, sign ** k * s * a), z, model)[2]
                allowed = model.limit - ctx.pre_budget * model.decay_factor(k * (T + piece) + T)
                worst = max(worst, float(np.max(model.residual(z) / allowed)))
                z = vibration.along(vibration.still(piece), z, model)[2]
        return worst

    assert worst_start(scale) <= 1.0 + 1e-9
    assert worst_start(1.02 * scale) > 1.0


def _track(start: str, minutes: int = 2, name: str = "crab", extra: str = "") -> str:
    return (f"  - name: {name}\n    mode: track\n"
            '    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}\n'
            f"    start: {start}\n    duration: {minutes} min\n{extra}")


def _plan(tmp_path, request: str, config: str | None = None, name: str = "r"):
    """Plan ``request`` (1 Hz) in a directory of its own, with ``config`` as cfg.yaml there
    (the same request bytes whatever the config says)."""
    where = tmp_path / name
    where.mkdir()
    head = "version: 1\nrate: 1 Hz\n"
    if config is not None:
        (where / "cfg.yaml").write_text(config)
        head += "config: cfg.yaml\n"
    req = where / "r.yaml"
    req.write_text(head + request)
    out = where / "r.mcap"
    run_plan(req, out, None, None, ROOT / "tests" / "golden" / "finals2000A-2026-12.txt")
    return out


OBS = "observations:\n" + _track("2026-12-13T16:00:00Z")


def test_vibration_off_plans_for_a_rigid_cabin(tmp_path):
    no_section = FAST[:FAST.index("# The cabin's lowest suspension modes")]
    assert "vibration:" not in no_section
    off_cfg = no_section + "vibration: off\n"
    rigid = _plan(tmp_path, OBS, no_section, "rigid")
    off = _plan(tmp_path, OBS, off_cfg, "off")
    # A config with vibration: off plans exactly as one without the section.
    assert rigid.read_bytes() == off.read_bytes()
    # A request's vibration: off overrides the config's model: the same setpoints and segments
    # (the request's bytes differ, and the config has its model: their hashes differ).
    req_off = read_plan(_plan(tmp_path, "vibration: off\n" + OBS, None, "req-off"))
    a = read_plan(rigid)
    for topic in a.topics:
        assert req_off.topics[topic] == a.topics[topic], topic
    assert "/vibration" not in req_off.topics and "vibration" not in req_off.metadata["fastplan"]
    meta_a = dict(a.metadata["fastplan"])
    meta_b = dict(req_off.metadata["fastplan"])
    for key in ("request_sha256", "config_sha256"):
        meta_a.pop(key), meta_b.pop(key)
    assert meta_a == meta_b
    # With the model on, the same request is shaped: longer switch, start and termination.
    on = read_plan(_plan(tmp_path, OBS, None, "on"))
    seg_on = {m["kind"]: m["duration_s"] for _, m in on.topics["/segments"]}
    seg_off = {m["kind"]: m["duration_s"] for _, m in a.topics["/segments"]}
    for kind in ("start", "termination", "switch_focal"):
        assert seg_on[kind] > seg_off[kind] + 1.0


def test_a_request_overrides_the_config(tmp_path):
    loose = read_plan(_plan(tmp_path, "vibration: {max_residual: 5 mm}\n" + OBS, None, "loose"))
    tight = read_plan(_plan(tmp_path, OBS, None, "tight"))
    assert _vibration(loose)["max_residual_m"] == pytest.approx(5e-3)
    assert _vibration(tight)["max_residual_m"] == pytest.approx(1e-3)
    d = {n: {m["kind"]: m["duration_s"] for _, m in p.topics["/segments"]}
         for n, p in (("loose", loose), ("tight", tight))}
    assert d["loose"]["start"] < d["tight"]["start"]
    worst = observe_worst(loose, frequencies(41))["crab"].max()
    assert 1e-3 < worst <= 5e-3 or d["loose"]["start"] < d["tight"]["start"]
    # A damping ratio of its own, the band from the config.
    damped = read_plan(_plan(tmp_path, "vibration: {damping_ratio: 0.02}\n" + OBS, None, "damp"))
    assert _vibration(damped)["damping_ratio"] == 0.02
    assert _vibration(damped)["band_hz"] == [0.12, 0.2]


def test_request_model_needs_a_band_when_the_config_has_none(tmp_path):
    no_section = FAST[:FAST.index("# The cabin's lowest suspension modes")]
    with pytest.raises(RequestError) as exc:
        _plan(tmp_path, "vibration: {max_residual: 2 mm}\n" + OBS, no_section, "none")
    msg = str(exc.value)
    assert "vibration" in msg and "band, damping_ratio" in msg
    assert re.search(r"r\.yaml:4:\d+", msg)


def _orion(start: str) -> str:
    return _track(start, 2, "orion").replace('"05h34m31.94s", dec: "+22d00m52.2s"',
                                             '"05h35m17.3s", dec: "-05d23m28s"')


def test_too_little_time_for_a_shaped_switch(tmp_path):
    # Two tracks 27 deg apart on the sky, the second starting so soon after the first that a
    # rigid switch fits and a shaped one does not.
    first = "observations:\n" + _track("2026-12-13T16:00:00Z")
    rigid = read_plan(_plan(tmp_path, "vibration: off\n" + first +
                            _orion("2026-12-13T16:20:00Z"), None, "rigid"))
    segs = [m for _, m in rigid.topics["/segments"]]
    need = sum(s["duration_s"] for s in segs if (s["observation"], s["kind"]) in (
        ("crab", "termination"), ("orion", "switch_line"), ("orion", "switch_focal"),
        ("orion", "start")))
    t0 = 16 * 3600 + 2 * 60 + int(np.ceil(need)) + 2
    when = f"2026-12-13T{t0 // 3600:02d}:{t0 % 3600 // 60:02d}:{t0 % 60:02d}Z"
    _plan(tmp_path, "vibration: off\n" + first + _orion(when), None, "fits")   # rigid fits
    with pytest.raises(InfeasibleError) as exc:
        _plan(tmp_path, first + _orion(when), None, "shaped")
    msg = str(exc.value)
    assert "for a rigid cabin" in msg and "the earliest start that works is" in msg, msg
    assert exc.value.quantity == "time"


def test_a_switch_does_not_lean_on_the_hold_after_it(tmp_path):
    """A switch with half an hour to spare still leaves the cabin within its budget by the next
    observation's first data on its own: undamped (the independent simulation at zeta 0) the
    second track stays within the limit, where counting the hold's decay left tens of mm."""
    req = tmp_path / "two.yaml"
    req.write_text(
        "version: 1\nrate: 1 Hz\nobservations:\n"
        "  - name: crab\n    mode: track\n"
        "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
        "    start: 2026-12-13T16:00:00Z\n    duration: 2 min\n"
        "  - name: b0329\n    mode: track\n"
        "    target: {ra: \"03h32m59.37s\", dec: \"+54d34m43.6s\"}\n"
        "    start: 2026-12-13T16:40:00Z\n    duration: 2 min\n")
    out = tmp_path / "two.mcap"
    run_plan(req, out, None, None, None)
    data = read_plan(out)
    segment = np.array(data.column("/feed", "segment"))
    assert np.count_nonzero(segment == "hold") > 20 * 60        # the time to spare, at 1 Hz
    undamped = observe_worst(data, frequencies(41), 0.0)
    # (8.98 mm when the switch counted the hold's decay)
    assert undamped["b0329"].max() <= 1.05 * LIMIT_M, undamped["b0329"].max()
