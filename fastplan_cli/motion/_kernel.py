"""Vectorised numerical kernels shared by the motion steps (private).

Everything here works on numpy arrays of candidate profiles at once, so that a search over a
family of profiles costs a handful of array operations rather than a Python loop per candidate.
Units: seconds, metres (or radians), and their derivatives.
"""

from __future__ import annotations

import math

import numpy as np

# Phase durations this much below zero (relative to the axis's natural time scale) are treated
# as rounding noise and clipped to zero; anything more negative makes the candidate invalid.
T_EPS = 1e-11
# Relative slack on |v| <= V and |a| <= A while deciding whether a candidate is admissible.
LIMIT_EPS = 1e-10


def velocity_change(va: float, aa: float, vb: float, ab: float, a_max: float, j_max: float):
    """Minimum-time jerk-limited change from (va, aa) to (vb, ab), in Python floats.

    The second-order problem (state v, a; control j) has a bang-bang solution with one switch
    and an optional plateau at +-a_max: jerk (s J, 0, -s J). Both signs s and, for the no-plateau
    case, both roots of the peak acceleration are tried; the fastest admissible one wins. Every
    caller asks for one change at a time, where numpy's overhead per operation would be most of
    the cost.

    Returns ``(durations (3,), sign, total, ok)``; where ``ok`` is false the durations are zero
    and ``total`` is inf.
    """
    va, aa, vb, ab = float(va), float(aa), float(vb), float(ab)
    eps = T_EPS * (1.0 + a_max / j_max)
    best_t, best_d, best_s = math.inf, [0.0, 0.0, 0.0], 1.0
    for s in (1.0, -1.0):
        a0 = s * aa
        a1 = s * ab
        dv = s * (vb - va)
        q = 0.5 * (2.0 * j_max * dv + a0 * a0 + a1 * a1)
        q_ok = q >= -1e-12 * a_max * a_max
        r = math.sqrt(fmax(q, 0.0))
        tp_acc = (dv - (2.0 * a_max * a_max - a0 * a0 - a1 * a1) / (2.0 * j_max)) / a_max
        for ap, tp, ok0 in ((r, 0.0, q_ok), (-r, 0.0, q_ok), (a_max, tp_acc, True)):
            t0 = (ap - a0) / j_max
            t2 = (ap - a1) / j_max
            ok = (ok0 and t0 >= -eps and t2 >= -eps and tp >= -eps
                  and ap <= a_max * (1 + LIMIT_EPS))
            t0 = fmax(t0, 0.0)
            t2 = fmax(t2, 0.0)
            tpc = fmax(tp, 0.0)
            tot = t0 + tpc + t2
            if ok and tot < best_t:
                best_t, best_s, best_d = tot, s, [t0, tpc, t2]
    return np.array(best_d), best_s, best_t, math.isfinite(best_t)


def integrate(p0, v0, a0, durations, jerks):
    """Integrate piecewise-constant jerk; returns end (p, v, a) and the (min, max) velocity.

    The velocity extremes include interior points where the acceleration crosses zero, so the
    result bounds |v| over the whole profile, not only at the phase boundaries.
    """
    durations, jerks = np.asarray(durations, dtype=float), np.asarray(jerks, dtype=float)
    if durations.ndim == 2 and durations.shape[0] <= SMALL and jerks.shape == durations.shape:
        return _integrate_small(p0, v0, a0, durations, jerks)
    p = np.asarray(p0, dtype=float) + 0.0 * durations[..., 0]
    v = np.asarray(v0, dtype=float) + 0.0 * durations[..., 0]
    a = np.asarray(a0, dtype=float) + 0.0 * durations[..., 0]
    vmin = v.copy()
    vmax = v.copy()
    for k in range(durations.shape[-1]):
        t = durations[..., k]
        j = jerks[..., k]
        with np.errstate(divide="ignore", invalid="ignore"):
            tz = np.where(j != 0.0, -a / j, -1.0)
        inside = (tz > 0.0) & (tz < t)
        vz = np.where(inside, v - np.where(j != 0.0, a * a / (2.0 * np.where(j != 0.0, j, 1.0)), 0.0), v)
        p = p + t * (v + t * (0.5 * a + t * j / 6.0))
        v = v + t * (a + 0.5 * t * j)
        a = a + t * j
        vmin = np.minimum(vmin, np.minimum(vz, v))
        vmax = np.maximum(vmax, np.maximum(vz, v))
    return p, v, a, vmin, vmax


SMALL = 16   # profiles per call below which Python floats beat numpy's per-call overhead


def _integrate_small(p0, v0, a0, durations, jerks):
    """:func:`integrate` for a few profiles (rows), with Python floats: the same operations in
    the same order, so the same numbers (a search calls it tens of thousands of times with one
    to eight profiles, where numpy's overhead per operation is most of the cost)."""
    n = durations.shape[0]
    p0s, v0s, a0s = (np.broadcast_to(np.asarray(x, dtype=float), (n,)).tolist()
                     for x in (p0, v0, a0))
    out = [[], [], [], [], []]
    for p, v, a, ds, js in zip(p0s, v0s, a0s, durations.tolist(), jerks.tolist()):
        for lst, x in zip(out, integrate_row(p, v, a, ds, js)):
            lst.append(x)
    return tuple(np.array(x) for x in out)


def integrate_row(p, v, a, ds, js):
    """One profile of :func:`integrate` in Python floats (lists of phase durations, jerks)."""
    z = 0.0 * ds[0]
    p, v, a = p + z, v + z, a + z
    vmin = vmax = v
    for t, j in zip(ds, js):
        vz = v
        if j != 0.0:
            tz = -a / j
            if tz > 0.0 and tz < t:
                vz = v - a * a / (2.0 * j)
        p = p + t * (v + t * (0.5 * a + t * j / 6.0))
        v = v + t * (a + 0.5 * t * j)
        a = a + t * j
        # vmin = fmin(vmin, fmin(vz, v)) and vmax = fmax(vmax, fmax(vz, v)), written out: this
        # loop runs a few hundred thousand times per map.
        lo = vz if vz < v or vz != vz else v
        hi = vz if vz > v or vz != vz else v
        if not (vmin < lo or vmin != vmin):
            vmin = lo
        if not (vmax > hi or vmax != vmax):
            vmax = hi
    return p, v, a, vmin, vmax


def fmin(x, y):
    """``np.minimum`` of two floats (NaN wins; of equal ones the second, as numpy)."""
    return x if x < y or x != x else y


def fmax(x, y):
    """``np.maximum`` of two floats (NaN wins; of equal ones the second, as numpy)."""
    return x if x > y or x != x else y


def bisect(f, lo, hi, n_iter: int = 80, ftol=0.0):
    """Vectorised bracketing root finder for sign changes of ``f`` on ``[lo, hi]``.

    Illinois-modified regula falsi with a plain bisection step every third iteration, so it
    keeps bisection's guarantee on the only-piecewise-smooth functions searched here (their
    structure changes where a plateau appears) while converging in about a dozen evaluations on
    the smooth pieces. Each bracket must contain a sign change (or a zero at an end); iteration
    stops for a bracket once ``|f| <= ftol`` or the bracket is a few ulp wide.
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    if lo.size == 0:
        return lo
    flo = f(lo)
    fhi = f(hi)
    ftol = np.broadcast_to(np.asarray(ftol, dtype=float), lo.shape)
    res = np.where(np.abs(flo) <= np.abs(fhi), lo, hi)
    done = (np.abs(flo) <= ftol) | (np.abs(fhi) <= ftol)
    last = np.zeros(lo.shape, dtype=int)
    for it in range(n_iter):
        mid = 0.5 * (lo + hi)
        if it % 3 == 2:
            x = mid
        else:
            den = fhi - flo
            with np.errstate(divide="ignore", invalid="ignore"):
                x = np.where(den != 0.0, (lo * fhi - hi * flo) / den, mid)
            x = np.where((x > lo) & (x < hi), x, mid)
        fx = f(x)
        res = np.where(done, res, x)
        done = done | (np.abs(fx) <= ftol) | (hi - lo <= 4e-16 * np.maximum(np.abs(x), 1e-300))
        if np.all(done):
            break
        left = np.sign(fx) == np.sign(flo)
        # Illinois: when the same end is replaced twice running, halve the other end's value.
        fhi = np.where(left & (last == 1), 0.5 * fhi, fhi)
        flo = np.where(~left & (last == -1), 0.5 * flo, flo)
        lo = np.where(left, x, lo)
        flo = np.where(left, fx, flo)
        hi = np.where(left, hi, x)
        fhi = np.where(left, fhi, fx)
        last = np.where(left, 1, -1)
    return res


def bisect_row(f, lo: float, hi: float, n_iter: int = 80, ftol: float = 0.0) -> float:
    """:func:`bisect` for one bracket of a function of one Python float: the same operations
    in the same order, so the same root (the family searches solve one to fifteen brackets at
    a time, where numpy's overhead per operation is most of the cost)."""
    flo = f(lo)
    fhi = f(hi)
    res = lo if abs(flo) <= abs(fhi) else hi
    if abs(flo) <= ftol or abs(fhi) <= ftol:
        return res
    last = 0
    for it in range(n_iter):
        mid = 0.5 * (lo + hi)
        if it % 3 == 2:
            x = mid
        else:
            den = fhi - flo
            x = (lo * fhi - hi * flo) / den if den != 0.0 else mid
            if not (x > lo and x < hi):
                x = mid
        fx = f(x)
        res = x
        if abs(fx) <= ftol or hi - lo <= 4e-16 * max(abs(x), 1e-300):
            break
        left = _sign(fx) == _sign(flo)
        if left:
            if last == 1:
                fhi = 0.5 * fhi
            lo, flo, last = x, fx, 1
        else:
            if last == -1:
                flo = 0.5 * flo
            hi, fhi, last = x, fx, -1
    return res


def _sign(x: float) -> float:
    """``np.sign`` of a float (NaN for NaN)."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0 if x == 0.0 else math.nan
