"""Property tests: limits never exceeded, boundary states met, durations hit."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fastplan_cli.errors import MotionError
from fastplan_cli.motion import (PathGeometry, State, fixed_duration, min_time, paper_min_time,
                                 path_fixed_duration, path_min_time, synchronise,
                                 velocity_fixed_duration, velocity_min_time)

from .conftest import MOTION, MOTION_SLOW
from .helpers import check_profile, problems


@MOTION
@given(problems(angular=True))
def test_time_optimal_respects_limits_and_reaches_target(case):
    s, t, lim = case
    plan = min_time(s, t, lim)
    check_profile(plan.profile, lim, s, t, duration=plan.block.t_min)
    assert plan.shape == "optimal" and plan.fallback_reason == ""


@MOTION
@given(problems(), st.floats(0.0, 2.0))
def test_prescribed_duration_is_hit(case, stretch):
    s, t, lim = case
    block = min_time(s, t, lim).block
    T = block.next_reachable(block.t_min * (1 + stretch) + stretch)
    plan = fixed_duration(s, t, lim, T)
    check_profile(plan.profile, lim, s, t, duration=T)


@MOTION
@given(problems())
def test_blocked_intervals_reject_and_their_ends_work(case):
    s, t, lim = case
    block = min_time(s, t, lim).block
    for lo, hi in block.blocked:
        try:
            fixed_duration(s, t, lim, 0.5 * (lo + hi))
        except MotionError as e:
            assert e.quantity == "duration" and e.axis == "axis"
        else:
            raise AssertionError("a duration inside a blocked interval was planned")
        check_profile(fixed_duration(s, t, lim, hi).profile, lim, s, t, duration=hi)
    if block.t_min > 1e-3:
        try:
            fixed_duration(s, t, lim, block.t_min * 0.99)
        except MotionError as e:
            assert e.limit == block.t_min
        else:
            raise AssertionError("a duration below the minimum was planned")


@MOTION
@given(problems(zero_a=True))
def test_paper_shape_has_no_constant_acceleration_phase(case):
    s, t, lim = case
    plan = paper_min_time(s, t, lim)
    check_profile(plan.profile, lim, s, t)
    p = plan.profile
    coasting = (p.j == 0) & (np.diff(p.t) > 1e-9)
    assert np.all(np.abs(p.a[:-1][coasting]) <= 1e-12)
    assert plan.shape == "paper"


@MOTION_SLOW
@given(problems(), st.integers(2, 4), st.data())
def test_synchronised_axes_share_one_duration(case, n, data):
    s, t, lim = case
    others = [data.draw(problems()) for _ in range(n - 1)]
    starts = [s] + [o[0] for o in others]
    targets = [t] + [o[1] for o in others]
    lims = [lim] + [o[2] for o in others]
    sp = synchronise(starts, targets, lims)
    for plan, a, b, lm in zip(sp.plans, starts, targets, lims):
        check_profile(plan.profile, lm, a, b, duration=sp.duration_s)
        assert plan.block.reachable(sp.duration_s)
    assert sp.duration_s == max(p.block.t_min for p in sp.plans) or any(
        p.block.blocked for p in sp.plans)


@MOTION
@given(problems(), st.floats(0.0, 3.0))
def test_velocity_interface(case, stretch):
    s, t, lim = case
    plan = velocity_min_time(s, t.v, t.a, lim)
    check_profile(plan.profile, lim, s, State(plan.profile.end.p, t.v, t.a))
    T = plan.profile.duration * (1 + stretch) + stretch
    try:
        fixed = velocity_fixed_duration(s, t.v, t.a, lim, T)
    except MotionError as e:
        # The velocity interface has blocked durations too (e.g. from a = A back to v = 0,
        # a = A: within 1 s the jerk limit cannot bring the integral of a back to zero); the
        # engine does not compute them, so it must refuse such a duration cleanly.
        assert e.quantity == "duration" and e.axis == "axis"
        assert s.a != 0.0 or t.a != 0.0
        return
    check_profile(fixed.profile, lim, s, State(fixed.profile.end.p, t.v, t.a), duration=T)


@MOTION_SLOW
@given(problems(zero_a=True), st.floats(1.0, 300.0), st.floats(0.0, 1.0))
def test_path_form_vector_limits(case, radius, stretch):
    _, _, lim = case
    geom = PathGeometry(abs(case[1].p - case[0].p) + 1e-3, 1.0 / radius)
    for plan in (path_min_time(geom, lim),):
        T = plan.plan.profile.duration
        t = np.linspace(0, T, 4001)
        v, a, j = plan.vector_magnitudes(t)
        assert v.max() <= lim.v_max * (1 + 1e-9)
        assert a.max() <= lim.a_max * (1 + 1e-9)
        assert j.max() <= lim.j_max * (1 + 1e-9)
        assert abs(plan.plan.profile.end.p - geom.length_m) <= 1e-9
        stretched = path_fixed_duration(geom, lim, T * (1 + stretch) + stretch)
        assert abs(stretched.plan.profile.duration - (T * (1 + stretch) + stretch)) <= 1e-9
        v, a, j = stretched.vector_magnitudes(np.linspace(0, stretched.plan.profile.duration, 4001))
        assert a.max() <= lim.a_max * (1 + 1e-9) and j.max() <= lim.j_max * (1 + 1e-9)
