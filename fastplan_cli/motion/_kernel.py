"""Vectorised numerical kernels shared by the motion steps (private).

Everything here works on numpy arrays of candidate profiles at once, so that a search over a
family of profiles costs a handful of array operations rather than a Python loop per candidate.
Units: seconds, metres (or radians), and their derivatives.
"""

from __future__ import annotations

import numpy as np

# Phase durations this much below zero (relative to the axis's natural time scale) are treated
# as rounding noise and clipped to zero; anything more negative makes the candidate invalid.
_T_EPS = 1e-11
# Relative slack on |v| <= V and |a| <= A while deciding whether a candidate is admissible.
_LIMIT_EPS = 1e-10


def velocity_change(va, aa, vb, ab, a_max: float, j_max: float):
    """Minimum-time jerk-limited change from (va, aa) to (vb, ab), vectorised.

    The second-order problem (state v, a; control j) has a bang-bang solution with one switch
    and an optional plateau at +-a_max: jerk (s J, 0, -s J). Both signs s and, for the no-plateau
    case, both roots of the peak acceleration are tried; the fastest admissible one wins.

    Returns ``(durations (..., 3), sign (...), total (...), ok (...))``; where ``ok`` is false the
    durations are zero and ``total`` is inf.
    """
    va, aa, vb, ab = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (va, aa, vb, ab)))
    shape = va.shape
    eps = _T_EPS * (1.0 + a_max / j_max)
    best_t = np.full(shape, np.inf)
    best_d = np.zeros(shape + (3,))
    best_s = np.ones(shape)
    for s in (1.0, -1.0):
        a0 = s * aa
        a1 = s * ab
        dv = s * (vb - va)
        q = 0.5 * (2.0 * j_max * dv + a0 * a0 + a1 * a1)
        q_ok = q >= -1e-12 * a_max * a_max
        r = np.sqrt(np.maximum(q, 0.0))
        tp_acc = (dv - (2.0 * a_max * a_max - a0 * a0 - a1 * a1) / (2.0 * j_max)) / a_max
        for ap, tp, ok0 in ((r, np.zeros(shape), q_ok), (-r, np.zeros(shape), q_ok),
                            (np.full(shape, a_max), tp_acc, np.ones(shape, bool))):
            t0 = (ap - a0) / j_max
            t2 = (ap - a1) / j_max
            ok = ok0 & (t0 >= -eps) & (t2 >= -eps) & (tp >= -eps) & (ap <= a_max * (1 + _LIMIT_EPS))
            t0 = np.maximum(t0, 0.0)
            t2 = np.maximum(t2, 0.0)
            tpc = np.maximum(tp, 0.0)
            tot = t0 + tpc + t2
            better = ok & (tot < best_t)
            best_t = np.where(better, tot, best_t)
            best_s = np.where(better, s, best_s)
            best_d = np.where(better[..., None], np.stack([t0, tpc, t2], axis=-1), best_d)
    return best_d, best_s, best_t, np.isfinite(best_t)


def integrate(p0, v0, a0, durations, jerks):
    """Integrate piecewise-constant jerk; returns end (p, v, a) and the (min, max) velocity.

    The velocity extremes include interior points where the acceleration crosses zero, so the
    result bounds |v| over the whole profile, not only at the phase boundaries.
    """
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


def bisect(f, lo, hi, n_iter: int = 64):
    """Vectorised bisection for sign changes of ``f`` on brackets ``[lo, hi]``.

    ``f`` maps an array of abscissae to values; each bracket must contain a sign change (or a
    zero at an end). Bisection rather than a faster secant method because the functions searched
    here are only piecewise smooth (their structure changes where a plateau appears).
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    if lo.size == 0:
        return lo
    flo = f(lo)
    for _ in range(n_iter):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        left = np.sign(fm) == np.sign(flo)
        lo = np.where(left, mid, lo)
        flo = np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
        if np.all(hi - lo <= 4e-16 * np.maximum(np.abs(hi), 1e-300)):
            break
    return 0.5 * (lo + hi)
