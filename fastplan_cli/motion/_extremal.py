"""The two extremal profile families that bound every reachable (duration, position) pair.

For a fixed duration T the admissible jerk functions form a convex set (the dynamics are linear
and |j|, |a|, |v| bounds are convex), so the reachable final positions are an interval
[L(T), U(T)]. By Pontryagin's principle the jerk of a position-maximising profile switches at
most twice (+, -, +), with plateaus where |a| = A and a cruise where v = V. Every such profile is
one of:

* push: jerk +J (held at a = +A once reached) for a time theta, then a tail of jerk -J, an
  optional plateau at a = -A, and +J into the target (v1, a1); theta runs from 0 to the push whose
  braking velocity is V, and the tail's trough has two roots (two branches of the family);
* arc: the minimum-time change to (V, 0), a cruise at V, the minimum-time change to (v1, a1).

U(T) is the best of these at duration T; L(T) is the mirror image (all signs flipped).
Profiles are built relative to p0 = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fastplan_cli.motion._kernel import (LIMIT_EPS, SMALL, T_EPS, fmax, fmin, integrate,
                                         integrate_row, velocity_change)


@dataclass(frozen=True)
class Problem:
    """One axis's boundary values (start v0, a0; target v1, a1) and limits V, A, J."""

    v0: float
    a0: float
    v1: float
    a1: float
    V: float
    A: float
    J: float


def theta_max(c: Problem, sg: float) -> float:
    """Longest push (s) in direction ``sg`` whose braking velocity stays within V."""
    a0, v0 = sg * c.a0, sg * c.v0
    A, J, V = c.A, c.J, c.V
    b0 = v0 + a0 * abs(a0) / (2 * J)
    a0p = max(a0, 0.0)
    # While a < 0 the push does not change the braking velocity, so the push can always run
    # until a = 0 (b0 <= V for an admissible start).
    if V <= b0:
        return max(0.0, -a0 / J)
    if V - b0 <= (A * A - a0p * a0p) / J:
        astar = math.sqrt(J * (V - b0) + a0p * a0p)
        return max(0.0, (astar - a0) / J)
    b_a = b0 + (A * A - a0p * a0p) / J
    return (A - a0) / J + (V - b_a) / A


def breakpoints(c: Problem, sg: float) -> list[float]:
    """Pushes (s) where a branch of the family starts, ends or changes structure.

    The tail's trough satisfies ap^2 = q(theta) with 2 q = g + a1^2 - 2 J v1, g = a^2 + 2 J v
    after the push. A branch begins or ends where q = 0 (the roots meet), where the shallow
    root reaches min(a_push, a1) (a tail phase vanishes), and the deep root gains a plateau
    where q = A^2. g is quadratic in theta while the push ramps and linear on its plateau, and
    h = 2 J v - a^2 is constant on the ramp, so all of these are closed-form. A window between two
    of them can be far narrower than any fixed grid spacing, hence the explicit list.
    """
    v0, a0, v1, a1 = sg * c.v0, sg * c.a0, sg * c.v1, sg * c.a1
    A, J = c.A, c.J
    tau_a = max((A - a0) / J, 0.0)
    v_a = v0 + a0 * tau_a + 0.5 * J * tau_a * tau_a
    base = 2.0 * J * v1 - a1 * a1
    out = [0.0, tau_a, max(0.0, -a0 / J), max(0.0, (a1 - a0) / J)]
    for K in (base, base + 2.0 * a1 * a1, base + 2.0 * A * A):
        # Ramp: 2 J^2 th^2 + 4 J a0 th + (a0^2 + 2 J v0 - K) = 0.
        qa, qb, qc = 2.0 * J * J, 4.0 * J * a0, a0 * a0 + 2.0 * J * v0 - K
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            for root in ((-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)):
                if 0.0 <= root <= tau_a:
                    out.append(root)
        out.append(tau_a + (K - A * A - 2.0 * J * v_a) / (2.0 * J * A))
    out.append(tau_a + (base + A * A - 2.0 * J * v_a) / (2.0 * J * A))
    return [x for x in out if math.isfinite(x) and x >= 0.0]


def tail(va, aa, vb, ab, a_max: float, j_max: float, br):
    """Jerk (-J, 0, +J) from (va, aa) to (vb, ab): down to a trough, optional plateau at -A, up.

    This is the last part of a position-maximising profile. It is not in general the
    minimum-time velocity change (that one jumps discontinuously as the start state moves);
    the trough solves ``(aa^2 + ab^2 - 2 ap^2) / (2J) = vb - va`` and ``br`` picks the root:
    +1 the shallow one (ap >= 0), -1 the deep one (clamped at -A, with a plateau there).
    Returns ``(durations (..., 3), ok)``.
    """
    A, J = a_max, j_max
    eps = T_EPS * (1.0 + A / J)
    dv = vb - va
    q = 0.5 * (aa * aa + ab * ab - 2.0 * J * dv)
    q_ok = q >= -1e-12 * A * A
    r = np.sqrt(np.maximum(q, 0.0))
    ap = np.where(br > 0, r, -r)
    deep = (br < 0) & ((ap < -A) | ~q_ok)
    ap = np.where(deep, -A, ap)
    tp = np.where(deep, ((aa * aa + ab * ab - 2.0 * A * A) / (2.0 * J) - dv) / A, 0.0)
    t0 = (aa - ap) / J
    t2 = (ab - ap) / J
    ok = (q_ok | deep) & (t0 >= -eps) & (t2 >= -eps) & (tp >= -eps)
    d = np.stack([np.maximum(t0, 0.0), np.maximum(tp, 0.0), np.maximum(t2, 0.0)], axis=-1)
    return np.where(ok[..., None], d, 0.0), ok


def family(c: Problem, theta, sg, br):
    """Evaluate the push family at pushes ``theta`` (s), directions ``sg``, tail roots ``br``.

    Returns ``(T, P, valid, durations (..., 5), jerks (..., 5))`` in the caller's (unmirrored)
    frame: P is the final position relative to the start.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.ndim == 1 and theta.size <= SMALL:
        return _family_small(c, theta, sg, br)
    sg = np.asarray(sg, dtype=float) + 0.0 * theta
    br = np.asarray(br, dtype=float) + 0.0 * theta
    v0, a0, v1, a1 = sg * c.v0, sg * c.a0, sg * c.v1, sg * c.a1
    A, J, V = c.A, c.J, c.V
    tau = np.minimum(theta, np.maximum((A - a0) / J, 0.0))
    sig = theta - tau
    a_th = a0 + J * tau
    v_th = v0 + a0 * tau + 0.5 * J * tau * tau + a_th * sig
    d_rest, ok = tail(v_th, a_th, v1, a1, A, J, br)
    d = np.stack([tau, sig, d_rest[..., 0], d_rest[..., 1], d_rest[..., 2]], axis=-1)
    zero = np.zeros_like(theta)
    j = np.stack([zero + J, zero, zero - J, zero, zero + J], axis=-1)
    p, _, _, vmin, vmax = integrate(0.0, v0, a0, d, j)
    valid = ok & (vmin >= -V * (1 + LIMIT_EPS)) & (vmax <= V * (1 + LIMIT_EPS))
    return theta + d_rest.sum(axis=-1), sg * p, valid, d, sg[..., None] * j


@dataclass(frozen=True)
class Arc:
    """Cruise-at-the-limit profile in direction ``sg``: duration T_V + cruise, position D_V + V cruise."""

    sg: float
    ok: bool
    t_v: float
    d_v: float
    d1: np.ndarray
    j1: np.ndarray
    d2: np.ndarray
    j2: np.ndarray

    def phases(self, cruise: float):
        """Durations and jerks of the arc with a cruise of ``cruise`` s."""
        d = np.concatenate([self.d1, [cruise], self.d2])
        j = np.concatenate([self.j1, [0.0], self.j2])
        return d, j


def arc(c: Problem, sg: float) -> Arc:
    """Build the arc profile in direction ``sg`` (unmirrored frame)."""
    v0, a0, v1, a1 = sg * c.v0, sg * c.a0, sg * c.v1, sg * c.a1
    d1, s1, t1, ok1 = velocity_change(v0, a0, c.V, 0.0, c.A, c.J)
    d2, s2, t2, ok2 = velocity_change(c.V, 0.0, v1, a1, c.A, c.J)
    j1 = sg * float(s1) * c.J * np.array([1.0, 0.0, -1.0])
    j2 = sg * float(s2) * c.J * np.array([1.0, 0.0, -1.0])
    ok = bool(ok1) and bool(ok2)
    if not ok:
        return Arc(sg, False, math.inf, 0.0, np.zeros(3), j1, np.zeros(3), j2)
    d = np.concatenate([d1, [0.0], d2])
    jj = np.concatenate([j1, [0.0], j2]) * sg
    p, _, _, vmin, vmax = integrate_row(0.0, v0, a0, d.tolist(), jj.tolist())
    ok = vmin >= -c.V * (1 + LIMIT_EPS) and vmax <= c.V * (1 + LIMIT_EPS)
    return Arc(sg, ok, float(t1 + t2), float(sg * p), d1, j1, d2, j2)


def _family_small(c: Problem, theta, sg, br):
    """:func:`family` for a few pushes, one :func:`family_row` each."""
    n = theta.size
    sgs, brs = (np.broadcast_to(np.asarray(x, dtype=float), (n,)).tolist() for x in (sg, br))
    return family_arrays([family_row(c, th, sgn, b)
                          for th, sgn, b in zip(theta.tolist(), sgs, brs)])


def family_arrays(rows: list):
    """:func:`family`'s arrays ``(T, P, valid, durations (n, 5), jerks (n, 5))`` of ``n``
    :func:`family_row` results."""
    n = len(rows)
    T, P, valid, D, Jk = zip(*rows) if rows else ((),) * 5
    return (np.array(T), np.array(P), np.array(valid, dtype=bool), np.array(D).reshape(n, 5),
            np.array(Jk).reshape(n, 5))


def family_row(c: Problem, th: float, sgn: float, b: float):
    """:func:`family` (with :func:`tail` and the integration) at one push, with Python floats:
    the same operations in the same order, so the same numbers. The bracketing searches call
    it some fifty thousand times per row transition of a map, where numpy's overhead per
    operation would be most of the cost. Returns ``(T, P, valid, durations (5), jerks (5))``
    as floats and lists."""
    d, ok = _push_tail(c, th, sgn, b)
    jerks = [0.0 + c.J, 0.0, 0.0 - c.J, 0.0, 0.0 + c.J]
    p, within = _integrated(c, sgn, d, jerks)
    return (th + (d[2] + d[3] + d[4]), sgn * p, ok and within, d, [sgn * x for x in jerks])


def family_row_valid(c: Problem, th: float, sgn: float, b: float) -> bool:
    """``family_row(c, th, sgn, b)[2]``, without integrating a push whose tail is not
    admissible (the search for a family's domain edge asks only this)."""
    d, ok = _push_tail(c, th, sgn, b)
    return ok and _integrated(c, sgn, d, [0.0 + c.J, 0.0, 0.0 - c.J, 0.0, 0.0 + c.J])[1]


def _integrated(c: Problem, sgn: float, d: list, jerks: list) -> tuple[float, bool]:
    """Final position of the push-family profile ``d`` (unmirrored frame) and whether its
    velocity stays within V."""
    vlim = c.V * (1 + LIMIT_EPS)
    p, _, _, vmin, vmax = integrate_row(0.0, sgn * c.v0, sgn * c.a0, d, jerks)
    return p, vmin >= -vlim and vmax <= vlim


def _push_tail(c: Problem, th: float, sgn: float, b: float) -> tuple[list, bool]:
    """The phase durations (5) of the push ``th`` and its tail (zeros where the tail is not
    admissible), and whether it is: :func:`family`'s push and :func:`tail` in floats."""
    A, J = c.A, c.J
    eps = T_EPS * (1.0 + A / J)
    v0, a0, v1, a1 = sgn * c.v0, sgn * c.a0, sgn * c.v1, sgn * c.a1
    tau = fmin(th, fmax((A - a0) / J, 0.0))
    sig = th - tau
    a_th = a0 + J * tau
    v_th = v0 + a0 * tau + 0.5 * J * tau * tau + a_th * sig
    dv = v1 - v_th
    q = 0.5 * (a_th * a_th + a1 * a1 - 2.0 * J * dv)
    q_ok = q >= -1e-12 * A * A
    r = math.sqrt(fmax(q, 0.0))
    ap = r if b > 0 else -r
    deep = b < 0 and (ap < -A or not q_ok)
    if deep:
        ap = -A
        tp = ((a_th * a_th + a1 * a1 - 2.0 * A * A) / (2.0 * J) - dv) / A
    else:
        tp = 0.0
    t0 = (a_th - ap) / J
    t2 = (a1 - ap) / J
    ok = (q_ok or deep) and t0 >= -eps and t2 >= -eps and tp >= -eps
    if not ok:
        return [tau, sig, 0.0, 0.0, 0.0], False
    return [tau, sig, fmax(t0, 0.0), fmax(tp, 0.0), fmax(t2, 0.0)], True
