"""The paper's profile shape (Fig. 6, Eq. 17): one triangular acceleration pulse per velocity
change, a cruise between.

Each velocity change dV is a linear rise and a linear fall of the acceleration with no plateau,
so dV = a_peak t / 2 (Eq. 17 with a_peak = A gives t = 2 V / A). The peak is A when the jerk
limit allows it (|dV| >= A^2 / J) and sqrt(J |dV|) otherwise; the paper's fixture (A = 25 mm/s^2,
a 400 mm/s switch) implies J = A^2 / dV = 1.5625 mm/s^3. The shape is defined for zero boundary
accelerations; for others the general solver is used and the plan says so (:data:`FALLBACK`).

Besides the position interface (:func:`paper_min_time`, :func:`paper_fixed_duration`) there is
the rest-to-rest move in closed form (:func:`paper_rest_to_rest`) and the velocity interface
(:func:`paper_velocity_min_time`, :func:`paper_velocity_fixed_duration`: one pulse, position
free), which a start segment's time warp from rest to d tau / dt = 1 is.
"""

from __future__ import annotations

import math

import numpy as np

from fastplan_cli.errors import MotionError
from fastplan_cli._arrays import unique
from fastplan_cli.motion import fixed as _fixed
from fastplan_cli.motion import minimum as _minimum
from fastplan_cli.motion import velocity as _velocity
from fastplan_cli.motion.minimum import AxisPlan, Block
from fastplan_cli.motion.profile import Limits, Profile, State, check_limits, check_state

FALLBACK = "the paper's shape needs zero boundary accelerations; used the general solver"


def _pulse_time(dv, A: float, J: float):
    """Duration (s) of one triangular pulse changing the velocity by ``dv``."""
    dv = np.abs(dv)
    return np.maximum(2.0 * dv / A, 2.0 * np.sqrt(dv / J))


def _phases(v0: float, vc: float, v1: float, cruise: float, A: float, J: float):
    d, j = [], []
    for k, dv in enumerate((vc - v0, v1 - vc)):
        tau = float(_pulse_time(dv, A, J))
        if tau > 0.0:
            jk = math.copysign(4.0 * abs(dv) / (tau * tau), dv)
            d += [0.5 * tau, 0.5 * tau]
            j += [jk, -jk]
        if k == 0:
            d.append(max(cruise, 0.0))
            j.append(0.0)
    return d, j


def _family(v0, v1, dp, vc, A, J, T=None):
    t1 = _pulse_time(vc - v0, A, J)
    t2 = _pulse_time(v1 - vc, A, J)
    D = 0.5 * (v0 + vc) * t1 + 0.5 * (vc + v1) * t2
    if T is None:
        return D, t1 + t2
    return D + vc * (T - t1 - t2) - dp, T - t1 - t2


def _turning_points(f, grid: np.ndarray, val: np.ndarray, iterations: int = 40) -> np.ndarray:
    """The maximiser and the minimiser of ``f`` about the grid's largest and smallest values,
    refined by golden section over the grid's neighbouring points: where ``f`` only just
    reaches zero there (a duration at or just above the shortest: two roots closer than the
    grid's spacing, or one where it touches zero) the grid alone shows no sign change."""
    ks = np.array([np.argmax(val), np.argmin(val)])
    a, b = grid[np.maximum(ks - 1, 0)], grid[np.minimum(ks + 1, grid.size - 1)]
    sign = np.array([-1.0, 1.0])           # minimise -f (the maximiser) and f (the minimiser)
    r = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(iterations):
        x1, x2 = b - r * (b - a), a + r * (b - a)
        left = sign * f(x1) <= sign * f(x2)
        a, b = np.where(left, a, x1), np.where(left, x2, b)
    return 0.5 * (a + b)


def _roots(f, lo: float, hi: float, special):
    grid = unique(np.concatenate([np.linspace(lo, hi, 801), np.clip(special, lo, hi)]))
    grid = unique(np.concatenate([grid, _turning_points(f, grid, f(grid))]))
    val = f(grid)
    k = np.nonzero(val[:-1] * val[1:] <= 0.0)[0]
    if k.size == 0:
        return np.zeros(0)
    from fastplan_cli.motion._kernel import bisect
    return bisect(f, grid[k], grid[k + 1])


def _check(start, target, limits, axis):
    check_limits(limits, axis)
    check_state(start, limits, axis, "start")
    check_state(target, limits, axis, "target")


def paper_min_time(start: State, target: State, limits: Limits, *, axis: str = "axis") -> AxisPlan:
    """Fastest profile of the paper's shape (triangular pulses, Eq. 17) from start to target.

    Falls back to :func:`~fastplan_cli.motion.minimum.min_time` (``fallback_reason`` set) when a
    boundary acceleration is non-zero. ``block`` holds this shape's minimum duration only.
    """
    _check(start, target, limits, axis)
    if start.a != 0.0 or target.a != 0.0:
        plan = _minimum.min_time(start, target, limits, axis=axis)
        return AxisPlan(axis, plan.profile, plan.block, "optimal", "paper", FALLBACK)
    V, A, J = limits.v_max, limits.a_max, limits.j_max
    v0, v1, dp = float(start.v), float(target.v), float(target.p) - float(start.p)
    best = None
    for vc in (V, -V):
        D, tp = _family(v0, v1, dp, vc, A, J)
        cruise = (dp - D) / vc
        if cruise >= 0.0:
            best = min(best or (math.inf,), (float(tp + cruise), vc, float(cruise)))
    special = np.array([v0, v1, v0 + A * A / J, v0 - A * A / J, v1 + A * A / J, v1 - A * A / J])
    for vc in _roots(lambda x: _family(v0, v1, dp, x, A, J)[0] - dp, -V, V, special):
        tp = float(_family(v0, v1, dp, vc, A, J)[1])
        best = min(best or (math.inf,), (tp, float(vc), 0.0))
    if best is None:
        raise MotionError(f"{axis}: no profile of the paper's shape reaches displacement {dp:.6g}",
                          axis=axis, quantity="displacement", value=dp)
    T, vc, cruise = best
    d, j = _phases(v0, vc, v1, cruise, A, J)
    prof = Profile.from_phases(start, d, j, duration=T)
    return AxisPlan(axis, prof, Block(T), "paper", "paper")


def paper_fixed_duration(start: State, target: State, limits: Limits, duration_s: float, *,
                         axis: str = "axis") -> AxisPlan:
    """Profile of the paper's shape lasting exactly ``duration_s`` (s): the cruise speed is chosen
    so the pulses and cruise fill the time; of several solutions the one with the longest cruise
    (gentlest pulses) is used. Falls back to the general fixed-duration step, with the reason in
    ``fallback_reason``, for non-zero boundary accelerations or when no cruise speed fits.
    """
    _check(start, target, limits, axis)
    if start.a != 0.0 or target.a != 0.0:
        plan = _fixed.fixed_duration(start, target, limits, duration_s, axis=axis)
        return AxisPlan(axis, plan.profile, plan.block, plan.shape, "paper", FALLBACK)
    V, A, J = limits.v_max, limits.a_max, limits.j_max
    v0, v1, dp = float(start.v), float(target.v), float(target.p) - float(start.p)
    T = float(duration_s)
    fastest = paper_min_time(start, target, limits, axis=axis)
    if abs(T - fastest.block.t_min) <= 1e-12 * (1.0 + T):
        # (the shortest duration itself, where the cruise speed is a double root)
        prof = fastest.profile
        return AxisPlan(axis, Profile.from_phases(start, np.diff(prof.t), prof.j, duration=T),
                        fastest.block, "paper", "paper")
    special = np.array([v0, v1, v0 + A * A / J, v0 - A * A / J, v1 + A * A / J, v1 - A * A / J])
    best = None
    for vc in _roots(lambda x: _family(v0, v1, dp, x, A, J, T)[0], -V, V, special):
        res, cruise = _family(v0, v1, dp, vc, A, J, T)
        if cruise >= -1e-12 * (1 + T) and abs(res) <= 1e-10 + 1e-12 * abs(dp):
            if best is None or cruise > best[1]:
                best = (float(vc), float(max(cruise, 0.0)))
    if best is None:
        plan = _fixed.fixed_duration(start, target, limits, T, axis=axis)
        return AxisPlan(axis, plan.profile, plan.block, plan.shape, "paper",
                        f"no cruise speed of the paper's shape fills {T:.9g} s; used the general "
                        f"solver")
    vc, cruise = best
    d, j = _phases(v0, vc, v1, cruise, A, J)
    prof = Profile.from_phases(start, d, j, duration=T)
    return AxisPlan(axis, prof, fastest.block, "paper", "paper")


def _rest_to_rest(D: float, limits: Limits) -> tuple[float, float]:
    """Cruise speed and cruise time (s) of the fastest rest-to-rest move of the paper's shape
    over ``D`` > 0 (m). Each pulse of duration tau covers vc tau / 2: with the two pulses to V
    (D >= V tau(V)) the rest is cruised at V; else there is no cruise and D = vc tau(vc), solved
    for vc on the branch where the peak is A (vc >= A^2 / J) or sqrt(J vc)."""
    V, A, J = limits.v_max, limits.a_max, limits.j_max
    tau_v = float(_pulse_time(V, A, J))
    if D >= V * tau_v:
        return V, D / V - tau_v
    vc = math.sqrt(0.5 * A * D)                             # D = 2 vc^2 / A
    if vc * J < A * A:
        vc = (0.5 * D * math.sqrt(J)) ** (2.0 / 3.0)        # D = 2 vc^1.5 / sqrt(J)
    return vc, 0.0


def paper_rest_to_rest_time(distance: float, limits: Limits) -> float:
    """Duration (s) of :func:`paper_min_time` from rest at 0 to rest at ``distance`` >= 0 (m),
    in closed form: a pulse up to the cruise speed, the cruise, a pulse down."""
    if distance <= 0.0:
        return 0.0
    vc, cruise = _rest_to_rest(distance, limits)
    return 2.0 * float(_pulse_time(vc, limits.a_max, limits.j_max)) + cruise


def paper_rest_to_rest(distance: float, limits: Limits) -> Profile:
    """The profile of :func:`paper_rest_to_rest_time` itself (two triangular pulses and the
    cruise between them), from rest at 0 to rest at ``distance`` >= 0 (m)."""
    if distance <= 0.0:
        return Profile.from_phases(State(0.0), [0.0], [0.0])
    vc, cruise = _rest_to_rest(distance, limits)
    d, j = _phases(0.0, vc, 0.0, cruise, limits.a_max, limits.j_max)
    return Profile.from_phases(State(0.0), d, j,
                               duration=paper_rest_to_rest_time(distance, limits))


def _velocity_check(start: State, v1: float, a1: float, limits: Limits, axis: str):
    check_limits(limits, axis)
    check_state(start, limits, axis, "start")
    check_state(State(0.0, v1, a1), limits, axis, "target")


def _pulse(start: State, v1: float, T: float, axis: str, t_min: float) -> AxisPlan:
    """One triangular pulse from ``start`` to velocity ``v1`` lasting ``T`` s (a hold when the
    velocity does not change)."""
    dv = float(v1) - float(start.v)
    d, j = [T], [0.0]
    if dv != 0.0:
        jk = 4.0 * dv / (T * T)
        d, j = [0.5 * T, 0.5 * T], [jk, -jk]
    return AxisPlan(axis, Profile.from_phases(start, d, j, duration=T), Block(t_min),
                    "paper", "paper")


def paper_velocity_min_time(start: State, v1: float, a1: float, limits: Limits, *,
                            axis: str = "axis") -> AxisPlan:
    """Fastest velocity change of the paper's shape from ``start`` to velocity ``v1`` (per s),
    position free: one triangular pulse of duration max(2 |dV| / A, 2 sqrt(|dV| / J)).
    Falls back to :func:`~fastplan_cli.motion.velocity.velocity_min_time` (``fallback_reason``
    set) when the start or target acceleration ``a1`` is not zero."""
    _velocity_check(start, v1, a1, limits, axis)
    if start.a != 0.0 or a1 != 0.0:
        plan = _velocity.velocity_min_time(start, v1, a1, limits, axis=axis)
        return AxisPlan(axis, plan.profile, plan.block, plan.shape, "paper", FALLBACK)
    tau = float(_pulse_time(float(v1) - float(start.v), limits.a_max, limits.j_max))
    return _pulse(start, v1, tau, axis, tau)


def paper_velocity_fixed_duration(start: State, v1: float, a1: float, limits: Limits,
                                  duration_s: float, *, axis: str = "axis") -> AxisPlan:
    """The velocity change of :func:`paper_velocity_min_time` lasting exactly ``duration_s``
    (s): one triangular pulse of that duration, peak 2 |dV| / T and jerk 4 |dV| / T^2 (both
    within the limits at or above the minimum duration). Raises :class:`MotionError` below the
    minimum; falls back to the general step for non-zero accelerations."""
    _velocity_check(start, v1, a1, limits, axis)
    if not (isinstance(duration_s, (int, float, np.floating)) and math.isfinite(duration_s)):
        raise MotionError(f"{axis}: duration {duration_s!r} is not a finite number",
                          axis=axis, quantity="duration", value=None)
    if start.a != 0.0 or a1 != 0.0:
        plan = _velocity.velocity_fixed_duration(start, v1, a1, limits, duration_s, axis=axis)
        return AxisPlan(axis, plan.profile, plan.block, plan.shape, "paper", FALLBACK)
    t_min = float(_pulse_time(float(v1) - float(start.v), limits.a_max, limits.j_max))
    T = float(duration_s)
    if T < t_min - 1e-12 * (1 + t_min):
        raise MotionError(f"{axis}: duration {T:.9g} s is below the minimum {t_min:.9g} s of "
                          f"this velocity change in the paper's shape; ask for at least "
                          f"{t_min:.9g} s", axis=axis, quantity="duration", value=T, limit=t_min)
    return _pulse(start, v1, T, axis, t_min)
