"""Step 1: the minimum duration of one axis and the durations above it that cannot be met.

The set of reachable durations is {T : L(T) <= p1 - p0 <= U(T)} (see ``_extremal``); it starts
at T_min and may have gaps above it when the boundary velocity or acceleration is non-zero, as
Ruckig's ``Block`` records. Its boundaries are among the durations where U or L crosses the
requested displacement, so each interval between two such candidates is classified by one
test inside it. The time-optimal profile is the extremal profile that reaches the displacement
at T_min: bang-bang in jerk, with plateaus at the acceleration limit and a cruise at the velocity
limit where those are reached (paper Eq. 10 takes the slowest axis's T_min as the common time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fastplan_cli.errors import MotionError
from fastplan_cli.motion import _reach
from fastplan_cli.motion._extremal import Problem
from fastplan_cli.motion.profile import Limits, Profile, State, check_limits, check_state


@dataclass(frozen=True)
class Block:
    """Reachable durations of one axis: [t_min, inf) minus the open ``blocked`` intervals (s)."""

    t_min: float
    blocked: tuple[tuple[float, float], ...] = ()

    def reachable(self, duration_s: float, tol: float = 1e-9) -> bool:
        """True if ``duration_s`` is at or above t_min and outside every blocked interval."""
        if duration_s < self.t_min - tol:
            return False
        return not any(lo + tol < duration_s < hi - tol for lo, hi in self.blocked)

    def next_reachable(self, duration_s: float) -> float:
        """Smallest reachable duration at or above ``duration_s``."""
        t = max(duration_s, self.t_min)
        for lo, hi in self.blocked:
            if lo < t < hi:
                t = hi
        return t


@dataclass(frozen=True)
class AxisPlan:
    """A planned axis: the profile, its reachable durations and how the shape was chosen.

    ``shape`` is the shape actually used ("optimal", "paper", "mixed" for a prescribed duration
    met by blending the two extremal profiles, "velocity" for the velocity interface);
    ``fallback_reason`` says why a requested shape was not used (empty when it was).
    """

    axis: str
    profile: Profile
    block: Block
    shape: str
    requested_shape: str
    fallback_reason: str = ""


def _problem(start: State, target: State, limits: Limits, axis: str) -> Problem:
    check_limits(limits, axis)
    check_state(start, limits, axis, "start")
    check_state(target, limits, axis, "target")
    return Problem(float(start.v), float(start.a), float(target.v), float(target.a),
                   float(limits.v_max), float(limits.a_max), float(limits.j_max))


def _tol_p(c: Problem, dp: float, T: float) -> float:
    return 1e-11 + 1e-12 * (abs(dp) + c.V * T)


def _analyse(c: Problem, dp: float, axis: str):
    """Return (Block, {duration: Extremal at an interval end}, Curves) for displacement ``dp``."""
    cv = _reach.curves(c)
    if not np.isfinite(cv.t_star):
        raise MotionError(
            f"{axis}: the target velocity and acceleration cannot be reached from the start "
            f"within the limits", axis=axis, quantity="target.v", value=c.v1, limit=c.V)
    cands: list[tuple[float, _reach.Extremal | None]] = [(cv.t_star, cv.star)]
    cands += [(T, e) for T, e in _reach.level_crossings(cv, dp) if T >= cv.t_star]
    cands += [(T, None) for T in _reach.folds(cv) if T > cv.t_star]
    cands.sort(key=lambda x: x[0])
    Tc = np.array([x[0] for x in cands])
    # Merge candidates closer than rounding so that each tested interval is genuine.
    keep = np.concatenate([[True], np.diff(Tc) > 1e-12 * (1 + Tc[1:])])
    idx = np.nonzero(keep)[0]
    groups = np.cumsum(keep) - 1
    Tc = Tc[idx]
    # Within a group of merged candidates keep a profile that reaches this displacement.
    ext: list[_reach.Extremal | None] = [None] * Tc.size
    for g, (T, e) in zip(groups, cands):
        if ext[g] is None and e is not None and abs(e.P - dp) <= _tol_p(c, dp, T):
            ext[g] = e
    mids = np.concatenate([0.5 * (Tc[:-1] + Tc[1:]), [Tc[-1] * 1.5 + 1.0]])
    U, L, _, _ = _reach.bounds_at(cv, np.concatenate([Tc, mids]))
    n = Tc.size
    tol = np.array([_tol_p(c, dp, T) for T in np.concatenate([Tc, mids])])
    ok = (L - tol <= dp) & (dp <= U + tol)
    ok_pt, ok_mid = ok[:n], ok[n:]
    first = None
    for i in range(n):
        if ok_pt[i] or ok_mid[i]:
            first = i
            break
    if first is None:
        raise MotionError(
            f"{axis}: no profile within the limits reaches displacement {dp:.6g}",
            axis=axis, quantity="displacement", value=dp, limit=None)
    t_min = float(Tc[first])
    blocked: list[tuple[float, float]] = []
    for i in range(first, n):
        if not ok_mid[i]:
            lo, hi = float(Tc[i]), float(Tc[i + 1]) if i + 1 < n else np.inf
            if blocked and blocked[-1][1] == lo:
                blocked[-1] = (blocked[-1][0], hi)
            else:
                blocked.append((lo, hi))
    if blocked and blocked[-1][1] == np.inf:
        blocked[-1] = (blocked[-1][0], _reachable_again(cv, c, dp, blocked[-1][0], axis))
    # Profiles at the ends of the reachable intervals, where recomputing U(T) or L(T) at exactly
    # that T would sit on the edge of a family's domain.
    edges = {float(Tc[i]): ext[i] for i in range(first, n) if ext[i] is not None}
    return Block(t_min, tuple(blocked)), edges, cv


def _reachable_again(cv, c: Problem, dp: float, lo: float, axis: str) -> float:
    """End of a blocked interval the candidate crossings missed (they can, when the start and
    target states coincide and the zero-duration profile touches the level). Every displacement
    is reachable for long enough durations (the speed bound lets the reach grow without limit
    and an admissible state can always be brought to rest and back), so search upwards."""

    def ok(T):
        U, L, _, _ = _reach.bounds_at(cv, np.array([T]))
        tol = _tol_p(c, dp, T)
        return bool(L[0] - tol <= dp <= U[0] + tol)

    hi = max(1.0, 2.0 * lo)
    for _ in range(80):
        if ok(hi):
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise MotionError(f"{axis}: no duration reaches displacement {dp:.6g}", axis=axis,
                          quantity="displacement", value=dp, limit=None)
    for _ in range(200):
        if hi - lo <= 1e-12 * (1.0 + hi):
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def reachable_durations(start: State, target: State, limits: Limits, *, axis: str = "axis") -> Block:
    """Minimum duration and blocked duration intervals (s) from ``start`` to ``target``.

    Raises :class:`MotionError` for inadmissible states or limits.
    """
    c = _problem(start, target, limits, axis)
    block, _, _ = _analyse(c, float(target.p) - float(start.p), axis)
    return block


def min_time(start: State, target: State, limits: Limits, *, axis: str = "axis") -> AxisPlan:
    """Time-optimal jerk-limited profile from ``start`` to ``target`` under ``limits``.

    Returns an :class:`AxisPlan` whose profile has duration ``block.t_min`` (s). Raises
    :class:`MotionError` (naming the axis, quantity, value and limit) when a boundary state
    cannot be held within the limits, a number is not finite, or a limit is not positive.
    """
    from fastplan_cli.motion.fixed import _profile_at

    c = _problem(start, target, limits, axis)
    dp = float(target.p) - float(start.p)
    block, edges, cv = _analyse(c, dp, axis)
    best = edges.get(block.t_min)
    if best is not None:
        prof = Profile.from_phases(start, best.d, best.j, duration=block.t_min)
    else:
        prof = _profile_at(cv, c, start, dp, block.t_min, axis, block)
    return AxisPlan(axis, prof, block, "optimal", "optimal")
