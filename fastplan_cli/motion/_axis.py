"""What the minimum-duration step (:mod:`.minimum`) and the prescribed-duration step
(:mod:`.fixed`) share: one axis's problem, its analysis into reachable durations
(:class:`Block`), and the profile of a reachable duration, the blend of the two extremal
profiles of that duration. Private to the package; the public names are re-exported by
:mod:`.minimum` and :mod:`.fixed`.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from fastplan_cli._arrays import unique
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


def problem(start: State, target: State, limits: Limits, axis: str) -> Problem:
    check_limits(limits, axis)
    check_state(start, limits, axis, "start")
    check_state(target, limits, axis, "target")
    return Problem(float(start.v), float(start.a), float(target.v), float(target.a),
                   float(limits.v_max), float(limits.a_max), float(limits.j_max))


def tol_p(c: Problem, dp: float, T: float) -> float:
    return 1e-11 + 1e-12 * (abs(dp) + c.V * T)


ANALYSED = 64   # analyses kept by :func:`analyse` (a search asks again within a few calls)


def analyse(c: Problem, dp: float, axis: str):
    """Return (Block, {duration: Extremal at an interval end}, Curves) for displacement ``dp``.

    A pure function of its arguments; the last ANALYSED distinct ones (compared bit for bit,
    so 0.0 and -0.0 differ) are kept, with their arrays and mapping read-only: a transition's
    search asks again for what it has just solved (the duration it settled on, when it builds
    the transition of that duration; a synchronised axis's reachable durations, then its
    profile), about one call in five when validating the bundled examples."""
    key = struct.pack("8d", c.v0, c.a0, c.v1, c.a1, c.V, c.A, c.J, dp)
    return _analysed(key, c, dp, axis)


@functools.lru_cache(maxsize=ANALYSED)
def _analysed(key: bytes, c: Problem, dp: float, axis: str):
    block, edges, cv = _analyse(c, dp, axis)
    arrays = [cv.theta, cv.sg, cv.br, cv.T, cv.P, cv.valid, cv.seg_ok, cv.star.d, cv.star.j]
    arrays += [x for a in cv.arcs for x in (a.d1, a.j1, a.d2, a.j2)]
    arrays += [x for e in edges.values() for x in (e.d, e.j)]
    for x in arrays:
        x.setflags(write=False)
    return block, MappingProxyType(edges), cv


def _analyse(c: Problem, dp: float, axis: str):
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
        if ext[g] is None and e is not None and abs(e.P - dp) <= tol_p(c, dp, T):
            ext[g] = e
    mids = np.concatenate([0.5 * (Tc[:-1] + Tc[1:]), [Tc[-1] * 1.5 + 1.0]])
    U, L, _, _ = _reach.bounds_at(cv, np.concatenate([Tc, mids]))
    n = Tc.size
    tol = np.array([tol_p(c, dp, T) for T in np.concatenate([Tc, mids])])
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
        blocked[-1] = (blocked[-1][0], reachable_again(cv, c, dp, blocked[-1][0], axis))
    # Profiles at the ends of the reachable intervals, where recomputing U(T) or L(T) at exactly
    # that T would sit on the edge of a family's domain.
    edges = {float(Tc[i]): ext[i] for i in range(first, n) if ext[i] is not None}
    return Block(t_min, tuple(blocked)), edges, cv


def reachable_again(cv, c: Problem, dp: float, lo: float, axis: str) -> float:
    """End of a blocked interval the candidate crossings missed (they can, when the start and
    target states coincide and the zero-duration profile touches the level). Every displacement
    is reachable for long enough durations (the speed bound lets the reach grow without limit
    and an admissible state can always be brought to rest and back), so search upwards."""

    def ok(T):
        U, L, _, _ = _reach.bounds_at(cv, np.array([T]))
        tol = tol_p(c, dp, T)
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


def blend(e_up: _reach.Extremal, e_lo: _reach.Extremal, lam: float, T: float):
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


def profile_at(cv, c, start: State, dp: float, T: float, axis: str, block: Block | None) -> Profile:
    U, L, upper, lower = _reach.bounds_at(cv, np.array([T]))
    U, L, e_up, e_lo = float(U[0]), float(L[0]), upper[0], lower[0]
    tol = tol_p(c, dp, T)
    if e_up is None or e_lo is None or not (L - tol <= dp <= U + tol):
        if block is None:
            block, _, _ = analyse(c, dp, axis)
        raise unreachable(axis, T, block)
    if abs(U - dp) <= tol:
        d, j = e_up.d, e_up.j
    elif abs(L - dp) <= tol:
        d, j = e_lo.d, e_lo.j
    else:
        lam = (dp - L) / (U - L)
        d, j = blend(e_up, e_lo, lam, T)
    return Profile.from_phases(start, d, j, duration=T)


def unreachable(axis: str, T: float, block: Block) -> MotionError:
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
