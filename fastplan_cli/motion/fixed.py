"""Step 2: a profile of one axis with a prescribed duration.

At a reachable duration T the two extremal profiles of exactly that duration end at L(T) and
U(T) with L(T) <= p1 - p0 <= U(T). Because the admissible jerk functions of duration T form a
convex set and the final position is linear in the jerk, the blend
``j = lam * j_upper + (1 - lam) * j_lower`` with ``lam = (dp - L) / (U - L)`` is admissible
(every limit holds pointwise for the blend as it does for both ends) and ends exactly at p1 with
the same final velocity and acceleration. For a rest-to-rest move the blend is the time-optimal
shape scaled down in velocity, acceleration and jerk; in general it has up to 14 phases.
"""

from __future__ import annotations

import math

import numpy as np

from fastplan_cli.errors import MotionError
from fastplan_cli._arrays import unique
from fastplan_cli.motion import _reach
from fastplan_cli.motion.minimum import AxisPlan, Block, _analyse, _problem, _tol_p
from fastplan_cli.motion.profile import Limits, Profile, State


def _blend(e_up: _reach.Extremal, e_lo: _reach.Extremal, lam: float, T: float):
    """Phases (durations, jerks) of the blend of two extremal profiles of duration T."""
    t_up = np.concatenate([[0.0], np.cumsum(e_up.d)])
    t_lo = np.concatenate([[0.0], np.cumsum(e_lo.d)])
    # Both ends have duration T up to rounding; clamp so the union has no sliver past T.
    bounds = unique(np.clip(np.concatenate([t_up, t_lo, [T]]), 0.0, T))
    keep = np.concatenate([[True], np.diff(bounds) > 1e-12 * (1.0 + T)])
    bounds = bounds[keep]
    bounds[-1] = T
    mid = 0.5 * (bounds[:-1] + bounds[1:])

    def jerk_at(tb, jj, t):
        k = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, jj.size - 1)
        return jj[k]

    j = lam * jerk_at(t_up, e_up.j, mid) + (1.0 - lam) * jerk_at(t_lo, e_lo.j, mid)
    return np.diff(bounds), j


def _profile_at(cv, c, start: State, dp: float, T: float, axis: str, block: Block | None) -> Profile:
    U, L, upper, lower = _reach.bounds_at(cv, np.array([T]))
    U, L, e_up, e_lo = float(U[0]), float(L[0]), upper[0], lower[0]
    tol = _tol_p(c, dp, T)
    if e_up is None or e_lo is None or not (L - tol <= dp <= U + tol):
        if block is None:
            block, _, _ = _analyse(c, dp, axis)
        raise _unreachable(axis, T, block)
    if abs(U - dp) <= tol:
        d, j = e_up.d, e_up.j
    elif abs(L - dp) <= tol:
        d, j = e_lo.d, e_lo.j
    else:
        lam = (dp - L) / (U - L)
        d, j = _blend(e_up, e_lo, lam, T)
    return Profile.from_phases(start, d, j, duration=T)


def _unreachable(axis: str, T: float, block: Block) -> MotionError:
    if T < block.t_min:
        return MotionError(
            f"{axis}: duration {T:.9g} s is below the minimum {block.t_min:.9g} s; "
            f"ask for at least {block.t_min:.9g} s", axis=axis, quantity="duration", value=T,
            limit=block.t_min)
    for lo, hi in block.blocked:
        if lo <= T <= hi:
            return MotionError(
                f"{axis}: duration {T:.9g} s lies in the blocked interval ({lo:.9g} s, {hi:.9g} s) "
                f"that no profile within the limits can meet; ask for at most {lo:.9g} s or at "
                f"least {hi:.9g} s", axis=axis, quantity="duration", value=T, limit=hi)
    return MotionError(f"{axis}: duration {T:.9g} s cannot be met within the limits",
                       axis=axis, quantity="duration", value=T, limit=block.t_min)


def fixed_duration(start: State, target: State, limits: Limits, duration_s: float, *,
                   axis: str = "axis") -> AxisPlan:
    """Profile from ``start`` to ``target`` lasting exactly ``duration_s`` (s).

    Raises :class:`MotionError` when the duration is not finite, below the minimum, or inside a
    blocked interval (the message names the interval and the nearest durations that work).
    """
    c = _problem(start, target, limits, axis)
    if not (isinstance(duration_s, (int, float, np.floating)) and math.isfinite(duration_s)):
        raise MotionError(f"{axis}: duration {duration_s!r} is not a finite number",
                          axis=axis, quantity="duration", value=None)
    dp = float(target.p) - float(start.p)
    block, edges, cv = _analyse(c, dp, axis)
    T = float(duration_s)
    for T_edge, e in edges.items():
        if abs(T - T_edge) <= 1e-12 * (1 + T):
            prof = Profile.from_phases(start, e.d, e.j, duration=T)
            return AxisPlan(axis, prof, block, "optimal", "optimal")
    if not block.reachable(T, tol=0.0):
        raise _unreachable(axis, T, block)
    prof = _profile_at(cv, c, start, dp, T, axis, block)
    return AxisPlan(axis, prof, block, "mixed", "optimal")
