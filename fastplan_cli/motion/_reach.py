"""The reachable set of (duration, final position) for one axis, sampled and refined (private).

``Curves`` samples both push families on a grid of push times. ``bounds_at`` finds, for given
durations T, the extremal profiles with exactly that duration and so the interval [L(T), U(T)]
of reachable final positions. ``level_crossings`` finds the durations at which U or L crosses a
given final position; these (with the minimum velocity-change time and the folds of the
families) are the only places where reachability of that position can change.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass

import numpy as np

from fastplan_cli._arrays import unique
from fastplan_cli.motion._extremal import (Arc, Problem, arc, breakpoints, family, family_arrays,
                                           family_row, family_row_valid, theta_max)
from fastplan_cli.motion._kernel import bisect_row, integrate_row, velocity_change

_GRID = 40


@dataclass(frozen=True)
class Extremal:
    """One extremal profile at a given duration: durations and jerks of its phases and its P."""

    P: float
    d: np.ndarray
    j: np.ndarray


@dataclass(frozen=True)
class Curves:
    """Both push families of an axis problem sampled on a grid of push times, the cruise arcs
    and the minimum velocity-change profile (:func:`sample`)."""

    c: Problem
    theta: np.ndarray  # grid of push times, both directions concatenated
    sg: np.ndarray
    br: np.ndarray  # tail root of each grid point (+1 shallow, -1 deep)
    T: np.ndarray
    P: np.ndarray
    valid: np.ndarray
    seg_ok: np.ndarray  # grid interval k -> k+1 lies within one direction and both ends valid
    arcs: tuple[Arc, Arc]
    t_star: float
    star: Extremal


CURVES_KEPT = 64   # axis problems whose sampled curves are kept (:func:`curves`)


def curves(c: Problem) -> Curves:
    """Both push families of ``c`` sampled on a grid of push times (:func:`sample`).

    A duration search plans the same axis problem at every step it takes (a rest-to-rest move
    under one set of limits, the mechanisms' own changes), and the sampling is most of what one
    plan of an axis costs, so the last CURVES_KEPT problems' curves are kept, keyed by the
    problem's exact values (their bit patterns: -0.0 and 0.0 stay apart). The arrays of what
    is kept are read-only."""
    return _kept(struct.pack("<7d", c.v0, c.a0, c.v1, c.a1, c.V, c.A, c.J))


@functools.lru_cache(maxsize=CURVES_KEPT)
def _kept(bits: bytes) -> Curves:
    cv = sample(Problem(*struct.unpack("<7d", bits)))
    for x in (cv.theta, cv.sg, cv.br, cv.T, cv.P, cv.valid, cv.seg_ok, cv.star.d, cv.star.j,
              *(getattr(a, f) for a in cv.arcs for f in ("d1", "j1", "d2", "j2"))):
        x.setflags(write=False)
    return cv


def sample(c: Problem) -> Curves:
    """Both push families of ``c`` sampled on a grid of push times, with the minimum
    velocity-change profile and the cruise arcs."""
    thetas, sgs, brs = [], [], []
    for sg, br in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
        tmax = theta_max(c, sg)
        special = unique(np.clip(breakpoints(c, sg) + [tmax], 0.0, tmax))
        # Each window between special pushes gets interior points of its own, so a branch
        # that lives only inside a narrow window is still sampled.
        inner = special[:-1, None] + np.diff(special)[:, None] * np.array([0.25, 0.5, 0.75])
        u = np.linspace(0.0, 1.0, _GRID)
        g = unique(np.concatenate([tmax * u * u, tmax * u, special, inner.ravel()]))
        thetas.append(g)
        sgs.append(np.full(g.size, sg))
        brs.append(np.full(g.size, br))
    theta = np.concatenate(thetas)
    sg = np.concatenate(sgs)
    br = np.concatenate(brs)
    T, P, valid, _, _ = family(c, theta, sg, br)
    theta, sg, br, T, P, valid = _with_domain_edges(c, theta, sg, br, T, P, valid)
    seg_ok = (sg[:-1] == sg[1:]) & (br[:-1] == br[1:]) & valid[:-1] & valid[1:]
    d, s, t_star, ok = velocity_change(c.v0, c.a0, c.v1, c.a1, c.A, c.J)
    j = float(s) * c.J * np.array([1.0, 0.0, -1.0])
    p_star = integrate_row(0.0, c.v0, c.a0, d.tolist(), j.tolist())[0]
    star = Extremal(float(p_star), np.asarray(d), j)
    return Curves(c, theta, sg, br, T, P, valid, seg_ok, (arc(c, 1.0), arc(c, -1.0)),
                  float(t_star) if bool(ok) else np.inf, star)


_EDGE_STEPS = 48   # bisection steps for a family's domain edge: 2^-48 of a grid interval


def _with_domain_edges(c: Problem, theta, sg, br, T, P, valid):
    """The grid (pushes, directions, roots and the family's T, P, valid there) with a point
    added just inside each edge of a family's domain that falls between two grid points.
    Without it the durations between the edge and the first valid grid point (T rises steeply
    there) belong to no grid interval, so no profile of such a duration is found although one
    exists (seen: 9.14-10.36 s of a row transition's axis)."""
    k = np.nonzero((sg[:-1] == sg[1:]) & (br[:-1] == br[1:]) & (valid[:-1] != valid[1:]))[0]
    if k.size == 0:
        return theta, sg, br, T, P, valid
    good_right = valid[k + 1]
    bad = np.where(good_right, theta[k], theta[k + 1]).tolist()
    good = np.where(good_right, theta[k + 1], theta[k]).tolist()
    at, rows = [], []
    for m, (s, b) in enumerate(zip(sg[k].tolist(), br[k].tolist())):
        for _ in range(_EDGE_STEPS):
            mid = 0.5 * (bad[m] + good[m])
            if family_row_valid(c, mid, s, b):
                good[m] = mid
            else:
                bad[m] = mid
        if good[m] != theta[k[m]] and good[m] != theta[k[m] + 1]:
            at.append(k[m] + 1)
            rows.append((good[m], s, b, *family_row(c, good[m], s, b)[:2]))
    if not at:
        return theta, sg, br, T, P, valid
    cols = list(zip(*rows))
    return (*(np.insert(x, at, col) for x, col in zip((theta, sg, br, T, P), cols)),
            np.insert(valid, at, True))


def _solve(c: Problem, which: int, level, lo, hi, sg, br, ftol):
    """The family (sg[i], br[i]) where its T (``which`` 0) or P (1) equals ``level[i]`` to
    ``ftol[i]``, one push in each bracket [lo[i], hi[i]]: :func:`family`'s arrays there, from
    the evaluations the root finder made."""
    rows = []
    for lv, a, b, s, r, tol in zip(*(np.asarray(y, dtype=float).tolist()
                                     for y in (level, lo, hi, sg, br, ftol))):
        seen: dict[float, tuple] = {}

        def f(th, s=s, r=r, lv=lv, seen=seen):
            row = seen[th] = family_row(c, th, s, r)
            return row[which] - lv
        rows.append(seen[bisect_row(f, a, b, ftol=tol)])   # the root is a point it evaluated
    return family_arrays(rows)


def _crossings(values: np.ndarray, level: np.ndarray, seg_ok: np.ndarray):
    """Grid intervals where ``values - level`` changes sign (including touching zero)."""
    f = values[None, :] - level[:, None]
    prod = f[:, :-1] * f[:, 1:]
    k_level, k_seg = np.nonzero((prod <= 0.0) & seg_ok[None, :])
    return k_level, k_seg


def bounds_at(cv: Curves, Ts):
    """For durations ``Ts`` (s) return (U, L, upper, lower): position bounds and the profiles.

    ``upper[i]``/``lower[i]`` is the :class:`Extremal` reaching U/L at ``Ts[i]`` (None where no
    admissible profile of that duration exists; then U = -inf and L = +inf).
    """
    c = cv.c
    Ts = np.atleast_1d(np.asarray(Ts, dtype=float))
    n = Ts.size
    k_t, k_seg = _crossings(cv.T, Ts, cv.seg_ok)
    lo = cv.theta[k_seg]
    hi = cv.theta[k_seg + 1]
    sg = cv.sg[k_seg]
    br = cv.br[k_seg]
    target = Ts[k_t]
    T_r, P_r, valid_r, d_r, j_r = _solve(c, 0, target, lo, hi, sg, br, 4e-16 * (1.0 + target))
    U = np.full(n, -np.inf)
    L = np.full(n, np.inf)
    upper: list[Extremal | None] = [None] * n
    lower: list[Extremal | None] = [None] * n
    for m in np.nonzero(valid_r)[0]:
        i = k_t[m]
        if sg[m] > 0 and P_r[m] > U[i]:
            U[i] = P_r[m]
            upper[i] = Extremal(float(P_r[m]), d_r[m], j_r[m])
        elif sg[m] < 0 and P_r[m] < L[i]:
            L[i] = P_r[m]
            lower[i] = Extremal(float(P_r[m]), d_r[m], j_r[m])
    for a in cv.arcs:
        if not a.ok:
            continue
        for i in np.nonzero(Ts >= a.t_v)[0]:
            cruise = Ts[i] - a.t_v
            P = a.d_v + a.sg * c.V * cruise
            d, j = a.phases(cruise)
            if a.sg > 0 and P > U[i]:
                U[i] = P
                upper[i] = Extremal(float(P), d, j)
            elif a.sg < 0 and P < L[i]:
                L[i] = P
                lower[i] = Extremal(float(P), d, j)
    # At exactly the minimum velocity-change time the only admissible profile is that change.
    for i in np.nonzero(np.abs(Ts - cv.t_star) <= 1e-13 * (1 + cv.t_star))[0]:
        if upper[i] is None:
            U[i] = cv.star.P
            upper[i] = cv.star
        if lower[i] is None:
            L[i] = cv.star.P
            lower[i] = cv.star
    return U, L, upper, lower


def level_crossings(cv: Curves, dp: float):
    """Durations at which U or L equals ``dp``, each with the extremal profile reaching it."""
    c = cv.c
    out: list[tuple[float, Extremal]] = []
    _, k_seg = _crossings(cv.P, np.array([dp]), cv.seg_ok)
    if k_seg.size:
        sg = cv.sg[k_seg]
        br = cv.br[k_seg]
        T_r, P_r, valid_r, d_r, j_r = _solve(c, 1, np.full(k_seg.size, dp), cv.theta[k_seg],
                                             cv.theta[k_seg + 1], sg, br,
                                             np.full(k_seg.size, 1e-14 * abs(dp) + 1e-18))
        for m in np.nonzero(valid_r)[0]:
            out.append((float(T_r[m]), Extremal(float(P_r[m]), d_r[m], j_r[m])))
    for a in cv.arcs:
        if a.ok and a.sg * (dp - a.d_v) >= 0.0:
            cruise = a.sg * (dp - a.d_v) / c.V
            d, j = a.phases(cruise)
            out.append((a.t_v + cruise, Extremal(float(dp), d, j)))
    return out


def folds(cv: Curves) -> list[float]:
    """Durations at local extrema of the push families' T(theta) (where U, L may kink or jump)."""
    T = cv.T
    dT = np.diff(T)
    ok = cv.seg_ok[:-1] & cv.seg_ok[1:]
    turn = (dT[:-1] * dT[1:] < 0) & ok
    return [float(T[k + 1]) for k in np.nonzero(turn)[0]]
