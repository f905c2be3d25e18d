"""Long focal switches slow down only where they cross the back-illumination ramp
(stages.ramp_windows, stages.slow_over): the profile itself, and drift's switch from park
against the same switch slowed over its whole path."""

import math

import numpy as np
import pytest

from examples import GOLDEN_IERS, REQUESTS
from fastplan_cli.input.request import parse_request
from fastplan_cli.motion.shapes import OPTIMAL
from fastplan_cli.plan import planner, stages


@pytest.mark.parametrize("windows,slowed", [([(30.0, 80.0)], 50.0), ([(0.0, 40.0)], 40.0),
                                            ([(60.0, 120.0)], 60.0),
                                            # (0-10 m is too short to speed up: crossed slowly)
                                            ([(10.0, 30.0), (70.0, 100.0)], 60.0)])
def test_slow_over_crosses_each_window_slowly(windows, slowed):
    L, vf, vs, A, J = 120.0, 0.4, 0.1, 0.015, 0.015
    got = stages.slow_over(L, windows, vf, vs, A, J, shape=OPTIMAL)
    assert got is not None
    prof, slowed_m = got
    assert slowed_m == pytest.approx(slowed)
    assert prof.start.p == 0 and prof.start.v == 0 and prof.start.a == 0
    assert abs(prof.end.p - L) < 1e-9 and abs(prof.end.v) < 1e-12 and abs(prof.end.a) < 1e-12
    x = prof.at(np.linspace(0.0, prof.duration, 200_001))
    assert x.v.min() >= -1e-12 and x.v.max() <= vf * (1 + 1e-12)
    assert np.abs(x.a).max() <= A * (1 + 1e-9) and np.abs(x.j).max() <= J * (1 + 1e-9)
    for lo, hi in windows:
        inside = (x.p >= lo) & (x.p <= hi)
        assert x.v[inside].max() <= vs * (1 + 1e-9)
    # Faster than crossing all of it at the slow speed, slower than none of it.
    full_fast = stages.slow_over(L, [], vf, vs, A, J, shape=OPTIMAL)[0].duration
    full_slow = stages.slow_over(L, [(0.0, L)], vf, vs, A, J, shape=OPTIMAL)[0].duration
    assert full_fast < prof.duration < full_slow
    # Continuous: each boundary state is the end of the phase before it.
    dt = np.diff(prof.t)
    p = prof.p[:-1] + dt * (prof.v[:-1] + dt * (0.5 * prof.a[:-1] + dt * prof.j / 6))
    assert np.allclose(p, prof.p[1:], atol=1e-9)


def test_a_stretch_too_short_to_speed_up_is_crossed_slowly():
    # 0-10 m cannot reach 0.4 m/s and slow to 0.1 m/s again before the window at 10 m.
    prof, slowed_m = stages.slow_over(120.0, [(10.0, 30.0)], 0.4, 0.1, 0.015, 0.015, shape=OPTIMAL)
    assert slowed_m == pytest.approx(30.0)        # the 10 m before the window joins it
    x = prof.at(np.linspace(0.0, prof.duration, 100_001))
    assert x.v[x.p <= 30.0].max() <= 0.1 * (1 + 1e-9)
    assert x.v.max() > 0.39
    assert stages.slow_over(0.05, [(0.0, 0.05)], 0.4, 0.1, 0.015, 0.015, shape=OPTIMAL) is None


def _switch(plan):
    return next(s for s in plan.segments if s.kind == "switch_focal")


def test_drift_switch_slows_only_over_the_ramp(monkeypatch, example_build):
    """drift's first focal switch crosses the ramp: slowed there only it meets the same
    budget in much less time than slowed all along (measured 352 s against 532 s), and
    outside the ramp it cruises faster than it does on it."""
    plan, _ = example_build("drift")
    seg = _switch(plan)
    # The same switch slowed all along: the example's first observation planned alone.
    text = (REQUESTS / "drift.yaml").read_text()
    first = parse_request(text[:text.index("  - name: zenith-drift")].encode(), "drift.yaml")
    monkeypatch.setattr(stages, "ramp_windows", lambda path, config: [])
    uniform = _switch(planner.build_plan(first, planner.Options(rate_hz=1, iers=GOLDEN_IERS))[0])
    monkeypatch.undo()
    assert seg.duration_s < 0.8 * uniform.duration_s
    t = np.linspace(seg.start_ns, seg.end_ns, 4001).round().astype(np.int64)
    fs = seg.feed.at(t)
    za = np.arctan2(np.hypot(fs.p[:, 0], fs.p[:, 1]), -fs.p[:, 2])
    speed = np.linalg.norm(fs.v, axis=1)
    knot = math.radians(26.4)      # configs/fast.yaml: back_illumination_deg's first row
    on_ramp, off_ramp = speed[za >= knot], speed[za < knot - math.radians(2)]
    assert on_ramp.size and off_ramp.size
    assert off_ramp.max() > 1.5 * on_ramp.max()
    # What info and the too-little-time message say of it: the speed and the stretch slowed.
    f, m = seg.info["slowed_to"], seg.info["slowed_over_m"]
    # (on most of the ramp: near its edges the shaper blends the two speeds)
    assert f in stages.SHAPED_SPEEDS[1:] and np.percentile(on_ramp, 75) <= 0.4 * f * (1 + 1e-6)
    length = np.linalg.norm(np.diff(fs.p, axis=0), axis=1).sum()
    assert 0 < m < length
    assert f"slowed to {f:.0%} of the switching speed over {m:.0f} m" in \
        stages.limit_words(seg, None)
