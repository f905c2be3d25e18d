"""Fixtures from the paper's Table 1, degenerate cases, errors, evaluation and the benchmark."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.errors import InfeasibleError, MotionError
from fastplan_cli.motion import (Limits, PathGeometry, State, fixed_duration, min_time,
                                 paper_fixed_duration, paper_min_time, path_min_time,
                                 synchronise, velocity_fixed_duration, velocity_min_time)

from .helpers import check_profile

SWITCH = Limits(0.4, 0.025, 0.005)
PAPER_J = 0.025 ** 2 / 0.4  # Eq. 17: a 400 mm/s change in one triangular 25 mm/s^2 pulse


def test_limits_of_a_config_axis():
    from fastplan_cli.input.config import AxisLimits
    assert Limits.of(AxisLimits(0.4, 0.025, 0.005)) == SWITCH
    assert Limits.of(AxisLimits(1.0, 2.0, 3.0)) == Limits(v_max=1.0, a_max=2.0, j_max=3.0)


def test_source_switch_time_optimal_521_s():
    plan = min_time(State(0, 0, 0), State(200, 0, 0), SWITCH)
    # 2 x (V/A + A/J) = 42 s of acceleration covering 8.4 m, then 191.6 m at 0.4 m/s.
    assert plan.profile.duration == pytest.approx(521.0, abs=1e-9)
    check_profile(plan.profile, SWITCH, State(0, 0, 0), State(200, 0, 0))


def test_source_switch_paper_shape_532_s():
    lim = Limits(0.4, 0.025, PAPER_J)
    assert PAPER_J == pytest.approx(1.5625e-3)
    plan = paper_min_time(State(0, 0, 0), State(200, 0, 0), lim)
    # Eq. 17: each pulse lasts 2 V / A = 32 s and covers 6.4 m; 187.2 m cruise at 0.4 m/s.
    assert plan.profile.duration == pytest.approx(532.0, abs=1e-9)
    assert plan.shape == "paper"
    x = plan.profile.extrema()
    assert x.a_max == pytest.approx(0.025) and x.v_max == pytest.approx(0.4)
    # The general solver with the same J is as fast (a triangle is optimal at J = A^2 / V).
    assert min_time(State(0, 0, 0), State(200, 0, 0), lim).profile.duration == pytest.approx(532.0)


def test_start_from_rest_to_tracking_speed():
    lim = Limits(0.4, 0.010, 0.005)
    plan = velocity_min_time(State(0, 0, 0), 0.0118, 0.0, lim)
    # dV = 11.8 mm/s < A^2/J = 20 mm/s, so a triangle at the jerk limit: 2 sqrt(dV / J).
    assert plan.profile.duration == pytest.approx(2 * math.sqrt(0.0118 / 0.005), rel=1e-12)
    assert plan.profile.end.v == pytest.approx(0.0118, abs=1e-12)
    # In the paper's shape (peak A = 10 mm/s^2, Eq. 17) the same start takes 2 dV / A = 2.36 s.
    paper = paper_min_time(State(0, 0, 0), State(0.0118 * 1.18, 0.0118, 0), Limits(0.4, 0.01, 0.01 ** 2 / 0.0118))
    assert paper.profile.t[2] == pytest.approx(2.36, rel=1e-12)
    # As a time warp tau(t) from rest to d tau/dt = 1 over a prescribed 30 s.
    warp = velocity_fixed_duration(State(0, 0, 0), 1.0, 0.0, Limits(2.0, 0.2, 0.1), 30.0)
    assert warp.profile.duration == 30.0 and warp.profile.end.v == pytest.approx(1.0, abs=1e-12)


def test_angles_at_typical_limits():
    deg = math.pi / 180
    lim = Limits(0.2 * deg, 0.02 * deg, 0.005 * deg)
    s, t = State(0.0, 0.0, 0.0), State(40 * deg, 0.01 * deg, 0.0)
    plan = min_time(s, t, lim)
    check_profile(plan.profile, lim, s, t)
    assert plan.profile.duration > 200.0


def test_zero_duration_and_tiny_moves():
    at_rest = min_time(State(5.0, 0, 0), State(5.0, 0, 0), SWITCH)
    assert at_rest.profile.duration == 0.0
    assert at_rest.profile.at(np.array([0.0, 1.0])).p.tolist() == [5.0, 5.0]
    held = fixed_duration(State(5.0, 0, 0), State(5.0, 0, 0), SWITCH, 10.0)
    assert np.all(held.profile.j == 0.0) and held.profile.end.p == 5.0
    tiny = min_time(State(0, 0, 0), State(1e-9, 0, 0), SWITCH)
    assert tiny.profile.duration == pytest.approx((32e-9 / 0.005) ** (1 / 3), rel=1e-9)
    check_profile(tiny.profile, SWITCH, State(0, 0, 0), State(1e-9, 0, 0))


def test_evaluation_is_vectorised_and_continues_outside():
    plan = min_time(State(0, 0.1, 0.01), State(30, -0.05, 0.002), SWITCH)
    p = plan.profile
    t = np.linspace(-1.0, p.duration + 1.0, 1001).reshape(7, 143)
    s = p.at(t)
    assert s.p.shape == (7, 143)
    before = p.at(np.array([-0.5]))
    j0 = p.j[0]
    assert before.a[0] == pytest.approx(0.01 - 0.5 * j0)
    assert before.j[0] == j0
    after = p.at(np.array([p.duration + 0.5]))
    assert after.j[0] == p.j[-1]
    assert after.a[0] == pytest.approx(0.002 + 0.5 * p.j[-1])


def test_errors_name_axis_quantity_value_limit():
    with pytest.raises(MotionError) as e:
        min_time(State(0, 0.39, 0.02), State(1, 0, 0), SWITCH, axis="winch3")
    assert e.value.axis == "winch3" and e.value.quantity == "start.v"
    assert e.value.limit == 0.4 and e.value.value > 0.4
    assert isinstance(e.value, InfeasibleError)
    with pytest.raises(MotionError) as e:
        min_time(State(0, 0, 0.03), State(1, 0, 0), SWITCH, axis="x")
    assert e.value.quantity == "start.a" and e.value.limit == 0.025
    with pytest.raises(MotionError) as e:
        min_time(State(0, 0, 0), State(math.nan, 0, 0), SWITCH, axis="x")
    assert e.value.quantity == "target.p"
    with pytest.raises(MotionError) as e:
        min_time(State(0, 0, 0), State(1, 0, 0), Limits(0.4, 0.0, 0.005), axis="x")
    assert e.value.quantity == "a_max"
    with pytest.raises(MotionError) as e:
        fixed_duration(State(0, 0, 0), State(200, 0, 0), SWITCH, 500.0, axis="x")
    assert e.value.quantity == "duration" and e.value.value == 500.0
    assert e.value.limit == pytest.approx(521.0)
    with pytest.raises(MotionError):
        fixed_duration(State(0, 0, 0), State(200, 0, 0), SWITCH, math.inf, axis="x")


def test_blocked_interval_is_reported_and_avoided():
    a = 0.012798286648424516
    s = State(0.0, 0.0, a)
    lim = Limits(0.25, a, 0.01171875)
    plan = min_time(s, s, lim)
    assert plan.profile.duration == 0.0
    (lo, hi), = plan.block.blocked
    assert lo == 0.0 and hi == pytest.approx(4.368481842662234, rel=1e-9)
    with pytest.raises(MotionError) as e:
        fixed_duration(s, s, lim, 2.0, axis="x")
    assert "blocked" in str(e.value)
    sp = synchronise([s, State(0, 0, 0)], [s, State(0.001, 0, 0)], [lim, lim], axes=["a", "b"])
    assert sp.duration_s == pytest.approx(hi) and sp.limiting_axis == "a"


def test_paper_shape_falls_back_for_nonzero_acceleration():
    plan = paper_min_time(State(0, 0, 0.01), State(10, 0, 0), SWITCH)
    assert plan.shape == "optimal" and plan.requested_shape == "paper"
    assert "zero boundary accelerations" in plan.fallback_reason
    stretched = paper_fixed_duration(State(0, 0, 0), State(200, 0, 0), Limits(0.4, 0.025, PAPER_J), 600.0)
    assert stretched.shape == "paper" and stretched.profile.duration == 600.0
    assert stretched.profile.end.p == pytest.approx(200.0, abs=1e-9)


def test_path_form_on_the_focal_sphere():
    plan = path_min_time(PathGeometry(200.0, 1 / 162.15), SWITCH)
    t = np.linspace(0, plan.plan.profile.duration, 200_001)
    v, a, j = plan.vector_magnitudes(t)
    assert a.max() <= 0.025 * (1 + 1e-9) and j.max() <= 0.005 * (1 + 1e-9)
    # 0.4^2 / 162.15 = 0.99 mm/s^2 of normal acceleration leaves sqrt(25^2 - 0.99^2) tangential.
    assert plan.scalar_limits.a_max == pytest.approx(math.sqrt(0.025 ** 2 - (0.16 / 162.15) ** 2))
    assert 521.0 < plan.plan.profile.duration < 521.1


@pytest.mark.bench
def test_bench_quick_runs():
    script = Path(__file__).resolve().parents[2] / "scripts" / "bench_motion.py"
    out = subprocess.run([sys.executable, str(script), "--quick"], capture_output=True,
                         text=True, check=True, timeout=120)
    assert "samples/s" in out.stdout and "time-optimal" in out.stdout


def test_durations_just_after_a_family_starts_are_reachable():
    """A row-transition axis (reversing at about 23 mm/s) whose deep-tail braking family
    starts between two grid points: before _reach._with_domain_edges, durations from the
    minimum 9.135 s up to 10.36 s (the first valid grid point) had no lower extremal, so
    fixed_duration refused 9.338 s although the Block called it reachable."""
    start = State(-9.137544636124413e-16, 0.02352286460493054, 3.051801488737353e-07)
    target = State(-1.0033446170484178e-15, -0.02363377672194207, 2.994577445952013e-07)
    lim = Limits(0.282842712474619, 0.0058121150561006385, 0.0058121150561006385)
    t_min = min_time(start, target, lim).profile.duration
    assert t_min == pytest.approx(9.135082090233205, abs=1e-9)
    for T in (9.14, 9.2, 9.338321012990654, 9.8, 10.3, 10.4):
        plan = fixed_duration(start, target, lim, T)
        assert plan.profile.duration == T
        check_profile(plan.profile, lim, start, target)
