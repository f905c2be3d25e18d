"""Limits checked on the sampled output, every sample, every mechanism, and the continuity
between consecutive samples.

The planner builds each segment to respect its limits; this module verifies that on what is
actually written, and names the first violation: time, mechanism, quantity, value and bound.
A bound on each sample's magnitudes cannot see a jump between samples (a profile that outlasts
its slot); the continuity checks difference consecutive samples against what the jerk limits
allow (:func:`continuity_violations`), across segment and chunk boundaries alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..input import limits
from ..input.config import Config
from ..units import NS, beyond, utc

SLACK = 1e-9   # relative allowance for floating-point rounding


@dataclass(frozen=True)
class Violation:
    """A limit exceeded at one sample: where, by what, and by how much (``value`` and
    ``limit`` in SI, ``scale`` to the display ``unit``)."""

    t_ns: int
    observation: str
    segment: str
    mechanism: str
    quantity: str
    value: float
    limit: float
    unit: str
    scale: float     # SI -> display unit
    warn_only: bool = False   # the config asks for a warning rather than a failure

    def message(self) -> str:
        where = (f"at {utc(self.t_ns, digits=3)} ({self.segment} of "
                 f"{self.observation!r}) the {self.mechanism} {self.quantity}")
        if math.isnan(self.value):
            return where
        value, limit = beyond(self.value * self.scale, self.limit * self.scale)
        return f"{where} is {value} {self.unit}, beyond its limit of {limit} {self.unit}"


_DEG = limits.DEG


def violations(sp, config: Config, continuity=None) -> list[Violation]:
    """Every kind of limit exceeded in the setpoints ``sp``, the earliest sample of each; with
    a :class:`Continuity` also the continuity between consecutive samples (from its last
    sample, the previous chunk's, on)."""
    out: list[Violation] = []
    if continuity is not None:
        out += continuity_violations(Track.of(sp), config, continuity)

    def check(values: np.ndarray, limit, mechanism, quantity, unit, scale, below=False,
              warn_only=False):
        limit = np.broadcast_to(np.asarray(limit, dtype=float), values.shape)
        if below:
            bad = values < limit * (1 - SLACK)
        else:
            bad = values > limit * (1 + SLACK) + 1e-15
        if np.any(bad):
            i = int(np.argmax(bad))
            out.append(Violation(int(sp.t_ns[i]), sp.observation[i], sp.segment[i], mechanism,
                                 quantity, float(values[i]), float(limit[i]), unit, scale,
                                 warn_only))

    table = config.limit_table
    kinds = np.asarray(sp.limits)
    for k, vec in enumerate((sp.v, sp.a, sp.j), start=1):
        rows = [r for r in table if r.feed_set is not None and r.power == k]
        lim = np.zeros(len(kinds))
        for r in rows:
            lim[kinds == r.feed_set] = r.limit
        check(np.linalg.norm(vec, axis=1), lim, "feed", rows[0].quantity, rows[0].unit,
              rows[0].scale)
    zenith = table.row("feed", "zenith angle")
    check(sp.zenith_angle, zenith.limit, "feed", zenith.quantity, zenith.unit, zenith.scale)
    sampled = limits.values(sp.cabin_omega, sp.cabin_tilt, sp.ab, sp.winch, sp.multibeam)
    for r in table:
        if r.key not in sampled:
            continue
        if not r.per_rope:
            check(np.abs(sampled[r.key]), r.limit, r.mechanism, r.quantity, r.unit, r.scale)
            continue
        values = sampled[r.key]
        over = np.abs(values) > r.limit * (1 + SLACK)          # NaN (no equilibrium): not here
        if np.any(over):
            i = int(np.argmax(np.any(over, axis=1)))
            k = int(np.argmax(np.where(np.isnan(values[i]), -np.inf, np.abs(values[i]))))
            out.append(Violation(int(sp.t_ns[i]), sp.observation[i], sp.segment[i],
                                 f"winch {k + 1}", r.quantity, float(abs(values[i, k])),
                                 r.limit, r.unit, r.scale))
    tensions = np.asarray(sp.tensions)
    floor = table.row("cable robot", "smallest cable tension")
    slack = ~np.all(np.isfinite(tensions), axis=1)
    if np.any(slack):
        i = int(np.argmax(slack))
        k = int(np.argmax(~np.isfinite(tensions[i])))
        out.append(Violation(int(sp.t_ns[i]), sp.observation[i], sp.segment[i],
                             f"cable {k + 1}", "tension (no static equilibrium: a rope would go "
                             "slack)", math.nan, floor.limit, floor.unit, floor.scale))
    finite = np.where(np.isfinite(tensions), tensions, np.nan)
    warn = config.tension_check == "warn"
    with np.errstate(invalid="ignore"):
        lo = np.nanmin(np.where(slack[:, None], np.inf, finite), axis=1)
        hi = np.nanmax(np.where(slack[:, None], -np.inf, finite), axis=1)
    for r, values in ((table.row("cable robot", "smallest cable tension"), lo),
                      (table.row("cable robot", "largest cable tension"), hi)):
        check(values, r.limit, r.mechanism, r.quantity, r.unit, r.scale, below=r.below,
              warn_only=warn)
    if sp.residual is not None:
        # The modelled suspension oscillation (plan/vibration.py) while observing.
        observing = np.asarray(sp.segment) == "observe"
        check(np.where(observing, sp.residual, 0.0), sp.max_residual, "cabin",
              "modelled residual oscillation", "mm", 1e3)
    return sorted(out, key=lambda v: v.t_ns)


class Warned(str):
    """A warning's text that also carries the instant it is about (``t_ns``), so that the
    writer can log it there; otherwise an ordinary string."""

    def __new__(cls, text: str, t_ns: int | None = None):
        self = super().__new__(cls, text)
        self.t_ns = t_ns
        return self


def enforce(sp, config: Config, warnings: list[str], continuity=None):
    """Raise InfeasibleError for the earliest limit exceeded in ``sp``; limits the config marks
    as warn-only are appended to ``warnings`` instead (once per kind, as :class:`Warned`). With
    a :class:`Continuity`, returns it carrying this chunk's last sample, for the next chunk."""
    from ..errors import InfeasibleError
    for v in violations(sp, config, continuity):
        if v.warn_only:
            key = f"{v.mechanism} {v.quantity}"
            if not any(w.startswith(key + ":") for w in warnings):
                warnings.append(Warned(f"{key}: {v.message()}", v.t_ns))
            continue
        raise InfeasibleError(v.message(), observation=v.observation, mechanism=v.mechanism,
                              quantity=v.quantity, value=v.value, limit=v.limit)
    if continuity is None or len(sp.t_ns) == 0:
        return continuity
    return replace(continuity, last=Track.of(sp).tail())


# --------------------------------------------------------------------------------------------
# Continuity between consecutive samples
#
# For x with |x'''| <= J on [t0, t0 + h] (x, x', x'' continuous), the Peano kernels of the
# corrected trapezoid rule (s^2/2 - s h/2 + h^2/12 for s in [0, h]: roots at
# s/h = (1 -+ 1/sqrt 3)/2, the integral of its absolute value h^3 / (18 sqrt 3)) and of the
# trapezoid rule (h/2 - s: h^2/4) give
#   |x1 - x0 - (v0 + v1) h/2 + (a1 - a0) h^2/12| <= J h^3 / (18 sqrt 3)   (0.032075 J h^3)
#   |v1 - v0 - (a0 + a1) h/2|                    <= J h^2 / 4
#   |a1 - a0|                                    <= J h
# for vectors too (|x'''| the magnitude). Equality needs the jerk at +-J with the kernel's
# sign throughout, so a plan within its jerk limits passes; a jump of a state between two
# samples does not (14.6 mm against a bound of 0.48 um for a transition at 10 Hz).

PEANO_POSITION = 1.0 / (18.0 * math.sqrt(3.0))
PEANO_VELOCITY = 0.25
ROUND = 256 * np.finfo(float).eps   # relative rounding allowed in a state and its differences
CONTINUITY = ("position continuity", "velocity continuity", "acceleration step")


@dataclass(frozen=True)
class Track:
    """The states the continuity check differences, per sample (N samples)."""

    t_ns: np.ndarray           # (N,)
    segment: np.ndarray        # (N,) index of the sample's segment in the plan
    kind: list                 # (N,) segment kind, for messages
    observation: list          # (N,)
    feed: np.ndarray           # (3, N, 3) position, velocity, acceleration, m, m/s, m/s^2
    ab: np.ndarray             # (3, N, 2) A-B angles, rates, accelerations, rad, ...
    multibeam: np.ndarray      # (3, N) angle, rate, acceleration
    cabin: np.ndarray          # (N, 3, 3) R_C
    cabin_rates: np.ndarray    # (2, N, 3) angular velocity and acceleration (site frame)
    chords: np.ndarray         # (3, N, 6) chord lengths, rates, accelerations

    @classmethod
    def of(cls, sp) -> "Track":
        return cls(np.asarray(sp.t_ns), np.asarray(sp.segment_index), list(sp.segment),
                   list(sp.observation), np.stack([sp.p, sp.v, sp.a]), sp.ab[:3],
                   sp.multibeam[:3], sp.cabin_rotation, sp.cabin_rates[:2], sp.cable[:3])

    def tail(self) -> "Track":
        """The last sample alone."""
        return self._slice(slice(-1, None))

    def head(self) -> "Track":
        """The first sample alone."""
        return self._slice(slice(0, 1))

    def _slice(self, k: slice) -> "Track":
        return Track(self.t_ns[k], self.segment[k], self.kind[k], self.observation[k],
                     self.feed[:, k], self.ab[:, k], self.multibeam[:, k], self.cabin[k],
                     self.cabin_rates[:, k], self.chords[:, k])

    def after(self, before: "Track") -> "Track":
        """``before``'s samples followed by these."""
        def cat(a, b, axis=0):
            return np.concatenate([a, b], axis=axis)
        return Track(cat(before.t_ns, self.t_ns), cat(before.segment, self.segment),
                     before.kind + self.kind, before.observation + self.observation,
                     cat(before.feed, self.feed, 1), cat(before.ab, self.ab, 1),
                     cat(before.multibeam, self.multibeam, 1), cat(before.cabin, self.cabin),
                     cat(before.cabin_rates, self.cabin_rates, 1),
                     cat(before.chords, self.chords, 1))


@dataclass(frozen=True)
class Continuity:
    """What the continuity check carries from one chunk to the next: each segment's feed-limit
    set, in plan order (``Segment.limits``), and the last sample already checked."""

    segment_limits: tuple
    last: Track | None = None


def _pair_feed_limits(config: Config, segment_limits, s0: np.ndarray, s1: np.ndarray):
    """(V, A, J) of the feed for each sample pair: the largest over every segment the pair
    spans (a pair can straddle a segment shorter than the sample period)."""
    fl = config.feed_limits
    per = np.array([[fl[k].speed, fl[k].acceleration, fl[k].jerk] for k in segment_limits])
    out = per[s0]
    for i in np.nonzero(s1 != s0)[0].tolist():
        lo, hi = sorted((int(s0[i]), int(s1[i])))
        out[i] = per[lo:hi + 1].max(axis=0)
    return out.T


def _rotation_bounds(w0: float, w1: float, w2: float) -> tuple[float, float, float]:
    """Bounds on |R' x|, |R'' x|, |R''' x| per unit |x| for a rotation whose angular velocity
    has |w| <= w0, |w'| <= w1, |w''| <= w2: R' = W R, R'' = (W' + W^2) R,
    R''' = (W'' + 2 W' W + W W' + W^3) R."""
    return w0, w1 + w0 * w0, w2 + 3 * w1 * w0 + w0 ** 3


def chord_jerk_bound(config: Config, V, A, J, L_min):
    """A bound on the third derivative of every cable chord while the feed stays within speed
    V, acceleration A and jerk J and the cabin and A-B rotator within their limits (the config
    gives the chords no jerk limit of their own). The anchor is ``p + R_C (anchor -
    ab_offset) - R_C R_AB feed_offset``; the feed frame turns at ``w_C + R_C w_AB`` with
    |w_AB| <= |ta'| + |tb'| (its derivatives by the product rule); a chord L = |D| of at least
    ``L_min`` has L''' = u.D''' + 3 D'_perp.D''/L - 3 |D'_perp|^2 (u.D')/L^2."""
    g = config.geometry
    x = float(np.max(np.linalg.norm(g.anchors - g.ab_offset, axis=1)))
    f = float(np.linalg.norm(g.feed_offset))
    c, ab = config.cabin.limits, config.ab_rotator.limits
    w = (2 * ab.speed, 2 * ab.acceleration + ab.speed ** 2,
         2 * ab.jerk + 3 * ab.acceleration * ab.speed + ab.speed ** 3)
    frame = (c.speed + w[0], c.acceleration + c.speed * w[0] + w[1],
             c.jerk + c.acceleration * w[0] + c.speed ** 2 * w[0] + 2 * c.speed * w[1] + w[2])
    q, r = _rotation_bounds(c.speed, c.acceleration, c.jerk), _rotation_bounds(*frame)
    d1, d2, d3 = (lim + x * qk + f * rk for lim, qk, rk in zip((V, A, J), q, r))
    return d3 + 3 * d1 * d2 / L_min + 3 * d1 ** 3 / L_min ** 2


def _per_pair(h, ndim: int):
    """A per-pair array (or scalar) shaped to broadcast against arrays of ``ndim`` axes whose
    first is the pair."""
    return h if np.ndim(h) == 0 else h.reshape((-1,) + (1,) * (ndim - 1))


def _residuals(x, h, dx=None):
    """Residuals of the three rules between consecutive samples of ``x`` = (position,
    velocity, acceleration) stacked on the first axis, samples on the second (any further
    axis is carried along); ``h``: the steps (a scalar when uniform); ``dx``: the position
    steps where they are not x1 - x0."""
    hb = _per_pair(h, x.ndim - 1)
    half = 0.5 * hb
    v0, a0, v1, a1 = x[1, :-1], x[2, :-1], x[1, 1:], x[2, 1:]
    da = a1 - a0
    rp = x[0, 1:] - x[0, :-1] if dx is None else dx.copy()
    t = v0 + v1
    t *= half
    rp -= t
    np.multiply(da, hb * hb / 12.0, out=t)
    rp += t
    rv = v1 - v0
    np.add(a0, a1, out=t)
    t *= half
    rv -= t
    return rp, rv, da


def _norm2(x):
    return x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1] + x[..., 2] * x[..., 2]


def _norm(x):
    """Magnitudes of the 3-vectors on the last axis."""
    return np.sqrt(_norm2(x))


def _rotation_vectors(R):
    """Rotation vectors (site frame) of R[k+1] R[k]^T. With M = sum_j c1_j c0_j^T over the
    columns c of the two matrices, vee((M - M^T)/2) = sum_j c0_j x c1_j / 2 = sin(angle) axis,
    and trace M = sum_j c1_j . c0_j = 1 + 2 cos(angle)."""
    c0, c1 = R[:-1], R[1:]
    cr = np.zeros((c0.shape[0], 3))
    tr = np.zeros(c0.shape[0])
    for j in range(3):
        a, b = c0[:, :, j], c1[:, :, j]
        cr[:, 0] += a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
        cr[:, 1] += a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
        cr[:, 2] += a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        tr += a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]
    v = 0.5 * cr
    s = _norm(v)
    ang = np.arctan2(s, 0.5 * (tr - 1.0))
    return v * np.divide(ang, s, out=np.ones_like(s), where=s > 0)[:, None]


class _Report:
    """Collects the first violating pair of each mechanism and quantity."""

    def __init__(self, track: Track):
        self.track, self.out = track, []

    def __call__(self, residuals, bounds, mechanisms, units, scale: float,
                 vector: bool = False):
        """``residuals``: per quantity, (pairs,) or (pairs, K) for K mechanisms named by
        ``mechanisms`` (a name, or one per column), or with ``vector`` (pairs, 3) vectors whose
        magnitudes count; ``bounds``: per quantity, broadcast against the magnitudes."""
        t = self.track
        for q, r, b, unit in zip(CONTINUITY, residuals, bounds, units):
            if vector:
                ok, val = _norm2(r) <= b * b, _norm
            else:
                ok, val = np.abs(r, out=r) <= b, np.abs
            if ok.all():                           # NaN is not
                continue
            bad = ~ok
            b = np.broadcast_to(b, bad.shape)
            cols = [(mechanisms, bad, r, b)] if bad.ndim == 1 else [
                (mechanisms[k], bad[:, k], r[:, k], b[:, k]) for k in range(bad.shape[1])]
            for name, col, rk, bk in cols:
                if col.any():
                    i = int(np.argmax(col))
                    self.out.append(Violation(int(t.t_ns[i]), t.observation[i], t.kind[i], name,
                                              f"{q} to the next sample", float(val(rk[i])),
                                              float(bk[i]), unit, scale))


def _bounds(J, h, X):
    """Bounds of the three rules for the jerk bound J over steps h (scalars, or per pair
    shaped to broadcast), with rounding allowances relative to the largest magnitude X of the
    differenced positions: a rate from differences over the 1 s Taylor stencil
    (mechanisms/rates.py) carries about eps X / (1 s) of rounding."""
    Jh = J * h * (1.0 + SLACK)
    tol = 2 * ROUND * X
    return PEANO_POSITION * h * h * Jh + tol, PEANO_VELOCITY * h * Jh + tol, Jh + tol


def continuity_violations(track: Track, config: Config, cont: Continuity) -> list[Violation]:
    """Continuity between consecutive samples (and from ``cont.last`` to the first) of the
    feed, A-B axes, multibeam, cabin orientation and cable chords, against the jerk bounds
    that apply: the feed's per pair (the largest of the segments it spans), each mechanism's
    own, and for the chords :func:`chord_jerk_bound`. Names the first violation of each
    mechanism and quantity (the earlier sample of the pair)."""
    out = [] if cont.last is None else _pairs(track.head().after(cont.last), config,
                                                cont.segment_limits)
    return out + _pairs(track, config, cont.segment_limits)


def _pairs(track: Track, config: Config, segment_limits) -> list[Violation]:
    if track.t_ns.size < 2:
        return []
    report = _Report(track)
    dt = np.diff(track.t_ns)
    h = dt[0] / NS if np.all(dt == dt[0]) else dt / NS      # uniform on a plan's grid
    V, A, J = _pair_feed_limits(config, segment_limits, track.segment[:-1], track.segment[1:])
    hp = _per_pair(h, 1)
    angle_units = ("deg", "deg/s", "deg/s^2")
    f = track.feed
    report(_residuals(f, h), _bounds(J, hp, np.sqrt(_norm2(f[0]).max())), "feed",
           ("mm", "mm/s", "mm/s^2"), 1e3, vector=True)
    report(_residuals(track.ab, h),
           _bounds(config.ab_rotator.limits.jerk, _per_pair(h, 2), config.ab_rotator.range),
           ("A-B rotator axis A", "A-B rotator axis B"), angle_units, _DEG)
    report(_residuals(track.multibeam, h),
           _bounds(config.multibeam.limits.jerk, hp, config.multibeam.range), "multibeam",
           angle_units, _DEG)
    # Cabin: its orientation's step against the angular velocity, |w''| <= the angular jerk
    # limit. The rotation vector of R1 R0^T is the Magnus series of w: its first term is the
    # integral of w, the second at most |w'| |w| h^3 / 12, the rest below (|w| h)^3.
    c = config.cabin.limits
    w = track.cabin_rates
    x = np.stack([w[0], w[0], w[1]])          # the first row stands in: dx is given
    bp, bv, ba = _bounds(c.jerk, hp, 3.0)
    bp = bp + (c.acceleration * c.speed / 12.0 + c.speed ** 3) * hp ** 3
    report(_residuals(x, h, dx=_rotation_vectors(track.cabin)), (bp, bv, ba), "cabin",
           angle_units, _DEG, vector=True)
    # Cable chords: no limit of their own; the bound the other limits imply.
    L = track.chords
    Jc = chord_jerk_bound(config, V, A, J, np.minimum(L[0, :-1], L[0, 1:]).min(axis=1) - V * hp)
    report(_residuals(L, h), _bounds(Jc[:, None], _per_pair(h, 2), L[0].max()),
           [f"cable {k + 1} chord" for k in range(L.shape[2])], ("mm", "mm/s", "mm/s^2"), 1e3)
    return report.out
