"""The paper's profile shape (Fig. 6, Eq. 17): one triangular acceleration pulse per velocity
change, a cruise between.

Each velocity change dV is a linear rise and a linear fall of the acceleration with no plateau,
so dV = a_peak t / 2 (Eq. 17 with a_peak = A gives t = 2 V / A). The peak is A when the jerk
limit allows it (|dV| >= A^2 / J) and sqrt(J |dV|) otherwise; the paper's fixture (A = 25 mm/s^2,
a 400 mm/s switch) implies J = A^2 / dV = 1.5625 mm/s^3. The shape is defined for zero boundary
accelerations; for others the general solver is used and the plan says so.
"""

from __future__ import annotations

import math

import numpy as np

from fastplan_cli.errors import MotionError
from fastplan_cli._arrays import unique
from fastplan_cli.motion import fixed as _fixed
from fastplan_cli.motion import minimum as _minimum
from fastplan_cli.motion.minimum import AxisPlan, Block
from fastplan_cli.motion.profile import Limits, Profile, State, check_limits, check_state

_FALLBACK = "the paper's shape needs zero boundary accelerations; used the general solver"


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


def _roots(f, lo: float, hi: float, special):
    grid = unique(np.concatenate([np.linspace(lo, hi, 801), np.clip(special, lo, hi)]))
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
        return AxisPlan(axis, plan.profile, plan.block, "optimal", "paper", _FALLBACK)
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
        return AxisPlan(axis, plan.profile, plan.block, plan.shape, "paper", _FALLBACK)
    V, A, J = limits.v_max, limits.a_max, limits.j_max
    v0, v1, dp = float(start.v), float(target.v), float(target.p) - float(start.p)
    T = float(duration_s)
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
    return AxisPlan(axis, prof, Block(paper_min_time(start, target, limits, axis=axis).block.t_min),
                    "paper", "paper")
