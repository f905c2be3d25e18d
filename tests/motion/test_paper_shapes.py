"""The paper's shape (Eq. 17) as the planner uses it: the rest-to-rest move in closed form, a
prescribed duration at and just above the shortest, the velocity interface (a start segment's
time warp), the path form, and the shapes by name (motion/shapes.py)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fastplan_cli.errors import MotionError
from fastplan_cli.motion import (SHAPES, Limits, PathGeometry, State, min_time,
                                 paper_fixed_duration, paper_min_time, paper_rest_to_rest,
                                 paper_rest_to_rest_time, paper_velocity_fixed_duration,
                                 paper_velocity_min_time, path_fixed_duration, path_min_time,
                                 velocity_min_time)

from .conftest import MOTION
from .helpers import check_profile, limits

SWITCH = Limits(0.4, 0.025, 0.005)      # configs/fast.yaml feed_limits.switch


def _pulses(prof, rel=1e-3):
    """The time (s) the profile spends with |a| within ``rel`` of its peak |a|, and the
    number of phases with a constant non-zero acceleration (plateaus)."""
    t = np.linspace(0.0, prof.duration, 400_001)
    a = np.abs(prof.at(t).a)
    near = float(np.count_nonzero(a >= (1 - rel) * a.max()) * (t[1] - t[0]))
    flat = (prof.j == 0) & (np.diff(prof.t) > 1e-9) & (np.abs(prof.a[:-1]) > 1e-12)
    return near, int(np.count_nonzero(flat))


def test_rest_to_rest_in_closed_form_matches_the_solver():
    rng = np.random.default_rng(17)
    for _ in range(200):
        d = 10 ** rng.uniform(-4, 2.5)
        lim = Limits(10 ** rng.uniform(-2, 0), 10 ** rng.uniform(-3, -0.5),
                     10 ** rng.uniform(-4, -1))
        ref = paper_min_time(State(0.0), State(d), lim).profile.duration
        assert abs(paper_rest_to_rest_time(d, lim) - ref) <= 1e-12 * ref
        prof = paper_rest_to_rest(d, lim)
        check_profile(prof, lim, State(0.0), State(d), duration=ref)
    assert paper_rest_to_rest_time(0.0, SWITCH) == 0.0


def test_a_200_m_switch_costs_eleven_seconds_more_than_the_optimal_one():
    # Two pulses of 2 V / A = 32 s against two trapezoids of V / A + A / J = 21 s.
    paper = paper_rest_to_rest(200.0, SWITCH)
    assert paper.duration == pytest.approx(532.0, abs=1e-9)
    assert min_time(State(0.0), State(200.0), SWITCH).profile.duration == pytest.approx(521.0)
    near, flat = _pulses(paper)
    assert flat == 0 and near < 0.1       # the peak only at the two pulses' apexes
    near, flat = _pulses(min_time(State(0.0), State(200.0), SWITCH).profile)
    assert flat == 2 and near > 20.0      # the optimal one's two 11 s plateaus


@pytest.mark.parametrize("stretch", [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.5])
@pytest.mark.parametrize("distance", [0.01, 5.0, 10.0, 200.0])
def test_a_prescribed_duration_at_or_just_above_the_shortest_keeps_the_shape(distance, stretch):
    # Just above the shortest the two cruise speeds that fill the time lie closer together
    # than the root search's grid; at it they coincide.
    T = paper_rest_to_rest_time(distance, SWITCH) * (1 + stretch)
    plan = paper_fixed_duration(State(0.0), State(distance), SWITCH, T)
    assert plan.shape == "paper" and plan.fallback_reason == ""
    check_profile(plan.profile, SWITCH, State(0.0), State(distance), duration=T)
    assert _pulses(plan.profile)[1] == 0


@MOTION
@given(limits(), st.floats(1e-4, 300.0), st.floats(0.0, 2.0))
def test_rest_to_rest_at_any_reachable_duration_keeps_the_shape(lim, distance, stretch):
    T = paper_rest_to_rest_time(distance, lim) * (1 + stretch)
    plan = paper_fixed_duration(State(0.0), State(distance), lim, T)
    assert plan.shape == "paper", plan.fallback_reason
    check_profile(plan.profile, lim, State(0.0), State(distance), duration=T)


def test_velocity_change_is_one_triangular_pulse():
    lim = Limits(1.0, 0.2, 0.1)     # a time warp from rest to d tau / dt = 1
    fast = paper_velocity_min_time(State(0.0), 1.0, 0.0, lim)
    # max(2 dV / A, 2 sqrt(dV / J)) = max(10, 6.32) s; the optimal change: dV/A + A/J = 7 s.
    assert fast.profile.duration == pytest.approx(10.0, abs=1e-12) and fast.shape == "paper"
    assert velocity_min_time(State(0.0), 1.0, 0.0, lim).profile.duration == pytest.approx(7.0)
    for plan, T in ((fast, 10.0), (paper_velocity_fixed_duration(State(0.0), 1.0, 0.0, lim, 25.0),
                                   25.0)):
        p = plan.profile
        assert p.duration == T and p.j.size == 2 and p.j[0] == -p.j[1] > 0
        assert p.end.v == pytest.approx(1.0, abs=1e-12) and abs(p.end.a) <= 1e-12
        assert p.extrema().a_max == pytest.approx(2.0 / T)       # peak 2 dV / T
        assert p.extrema().j_abs_max <= lim.j_max
    down = paper_velocity_fixed_duration(State(3.0, 1.0), 0.0, 0.0, lim, 12.0).profile
    assert down.end.v == pytest.approx(0.0, abs=1e-12) and down.end.p == pytest.approx(9.0)
    with pytest.raises(MotionError, match="below the minimum 10 s"):
        paper_velocity_fixed_duration(State(0.0), 1.0, 0.0, lim, 9.0)
    hold = paper_velocity_fixed_duration(State(0.0, 0.5), 0.5, 0.0, lim, 4.0).profile
    assert hold.duration == 4.0 and hold.end.p == pytest.approx(2.0)


def test_velocity_change_falls_back_for_a_nonzero_acceleration():
    lim = Limits(1.0, 0.2, 0.1)
    for plan in (paper_velocity_min_time(State(0.0), 0.8, 0.05, lim),
                 paper_velocity_fixed_duration(State(0.0, 0.0, 0.05), 1.0, 0.0, lim, 20.0)):
        assert plan.requested_shape == "paper" and plan.shape != "paper"
        assert "zero boundary accelerations" in plan.fallback_reason


def test_path_form_in_the_paper_shape():
    geom = PathGeometry(200.0, 1 / 162.15)
    paper, optimal = path_min_time(geom, SWITCH, shape="paper"), path_min_time(geom, SWITCH)
    assert paper.plan.shape == "paper"
    assert paper.plan.profile.duration > optimal.plan.profile.duration + 10.0
    t = np.linspace(0, paper.plan.profile.duration, 200_001)
    _, a, j = paper.vector_magnitudes(t)
    assert a.max() <= 0.025 * (1 + 1e-9) and j.max() <= 0.005 * (1 + 1e-9)
    assert _pulses(paper.plan.profile)[1] == 0
    stretched = path_fixed_duration(geom, SWITCH, 600.0, shape="paper")
    assert stretched.plan.shape == "paper" and stretched.plan.profile.duration == 600.0
    with pytest.raises(MotionError, match="profile shape 'fast' is not one of optimal, paper"):
        path_min_time(geom, SWITCH, shape="fast")


def test_the_shapes_by_name():
    assert tuple(SHAPES) == ("optimal", "paper")
    lim = Limits(0.4, 0.025, 0.005)
    for name, shape in SHAPES.items():
        assert shape.name == name
        r2r = shape.rest_to_rest(10.0, lim)
        assert r2r.duration == pytest.approx(
            shape.min_time(State(0.0), State(10.0), lim).profile.duration, rel=1e-12)
        assert shape.path_min_time(PathGeometry(10.0), lim).plan.shape == name
        assert shape.velocity_min_time(State(0.0), 0.2, 0.0, lim).profile.end.v == \
            pytest.approx(0.2)
    # 10 m (the park line): no cruise, two pulses of peak 25 mm/s^2 to vc = sqrt(A D / 2),
    # 4 vc / A = 56.6 s, against 46 s for the optimal trapezoids.
    assert SHAPES["paper"].rest_to_rest(10.0, lim).duration == pytest.approx(
        4 * math.sqrt(10.0 / (2 * 0.025)), rel=1e-12)
    assert SHAPES["optimal"].rest_to_rest(10.0, lim).duration == pytest.approx(46.0, rel=1e-12)
