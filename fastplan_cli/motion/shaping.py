"""Input shaping: jerk-limited profiles that leave a lightly damped mode (a band of them) still.

A *shaper* is a train of positive impulses ``amp[i]`` at times ``t[i]`` (``t[0] = 0``, amplitudes
summing to 1). Convolving a profile with it, ``g(t) = sum_i amp[i] f(t - t[i])``, gives a convex
combination of delayed copies, so |v|, |a| and |j| of ``g`` (and of vector profiles built from
such axes) stay within any limits ``f`` obeys; the result is again piecewise constant in jerk,
lasting ``D = t[-1]`` longer. Outside [0, T] the profile is continued with zero jerk, so a
profile that starts at rest (or at constant velocity) keeps its start state (up to a position
offset of ``-v0 * centroid``), and its end state maps in closed form (:func:`shaped_end`).

The oscillator is ``x'' + 2 zeta w x' + w^2 x = -a(t)`` (a the profile's acceleration), in
complex modal form ``z = x' - conj(s) x``, ``s = -zeta w + i w_d``: ``z' = s z - a``, with
``x = Im(z) / w_d``. A profile's *phasor* is ``z`` at its end from rest at its start, per
frequency; convolution multiplies the free part of it by the shaper's :meth:`Shaper.factor`.

Shapers here are series of zero-vibration (ZV) shapers whose zeros sit at the Chebyshev nodes of
the band (:func:`spread`): that placement is the minimax one (log |factor| is a sum of
log |cos|, which near each zero behaves like a polynomial factor), and measured within 0.2-1.5 s of
the shortest positive shaper a linear programme finds for the same attenuation (docs/design.md,
"Vibration"). Where a profile's residual is uneven over the band, :func:`tailored` finds that
programme's shaper for the profile itself (motion/game.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from fastplan_cli._arrays import chebyshev_nodes as unit_chebyshev_nodes
from fastplan_cli._arrays import unique
from fastplan_cli.errors import MotionError
from fastplan_cli.motion import game
from fastplan_cli.motion.profile import Limits, Profile, State

MERGE_S = 1e-9      # impulse times (and phase boundaries) closer than this are merged


@dataclass(frozen=True)
class Band:
    """The modes to keep still: frequencies ``f_hz`` (Hz) and one damping ratio, with their
    angular frequencies ``w``, damped ``w_d`` and poles ``s = -zeta w + i w_d`` (rad/s)."""

    f_hz: np.ndarray
    zeta: float
    w: np.ndarray = field(init=False, repr=False)
    w_d: np.ndarray = field(init=False, repr=False)
    s: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        f = np.asarray(self.f_hz, dtype=float)
        w = 2 * math.pi * f
        w_d = w * math.sqrt(1.0 - self.zeta ** 2)
        for name, value in (("f_hz", f), ("w", w), ("w_d", w_d),
                            ("s", -self.zeta * w + 1j * w_d)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def grid(cls, lo_hz: float, hi_hz: float, zeta: float, n: int) -> "Band":
        return cls(np.linspace(lo_hz, hi_hz, n), float(zeta))


@dataclass(frozen=True)
class Shaper:
    """Positive impulses ``amp`` (summing to 1) at sorted times ``t`` (s) from 0."""

    t: np.ndarray
    amp: np.ndarray
    parts: tuple["Shaper", ...] = ()   # the shapers it is the series of (see :func:`series`)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def centroid(self) -> float:
        return float(self.amp @ self.t)

    @property
    def moment2(self) -> float:
        """sum amp (D - t)^2, s^2."""
        return float(self.amp @ (self.duration - self.t) ** 2)

    def factor(self, s: np.ndarray) -> np.ndarray:
        """sum amp e^{s (D - t)}: what convolution does to a free oscillation with pole ``s``,
        observed at the shaped profile's end (1 for no shaping)."""
        s = np.asarray(s)
        return np.exp(s[..., None] * (self.duration - self.t)) @ self.amp


IDENTITY = Shaper(np.zeros(1), np.ones(1))


def _merge(t: np.ndarray, amp: np.ndarray) -> Shaper:
    order = np.argsort(t, kind="stable")
    t, amp = t[order], amp[order]
    keep = np.concatenate([[True], np.diff(t) > MERGE_S])
    groups = np.cumsum(keep) - 1
    merged = np.zeros(int(groups[-1]) + 1)
    np.add.at(merged, groups, amp)
    times = t[keep] - t[0]
    for arr in (times, merged):
        arr.setflags(write=False)
    return Shaper(times, merged / merged.sum())


def zv(f_hz: float, zeta: float) -> Shaper:
    """Zero-vibration shaper for one mode: two impulses half a damped period apart, the second
    smaller by the decay over that half period (Singer & Seering 1990)."""
    if not (f_hz > 0 and 0.0 <= zeta < 1.0):
        raise MotionError(f"shaper: frequency {f_hz!r} Hz and damping ratio {zeta!r} must be "
                          "positive and in [0, 1)", quantity="frequency", value=f_hz)
    k = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
    half = 0.5 / (f_hz * math.sqrt(1.0 - zeta * zeta))
    return Shaper(np.array([0.0, half]), np.array([1.0, k]) / (1.0 + k))


def series(parts) -> Shaper:
    """The convolution of shapers (their factors multiply); it keeps its parts, so that
    :func:`convolve` can apply them one after the other."""
    parts = tuple(parts)
    t, amp = np.zeros(1), np.ones(1)
    for p in parts:
        t = (t[:, None] + p.t[None, :]).ravel()
        amp = (amp[:, None] * p.amp[None, :]).ravel()
    return replace(_merge(t, amp), parts=tuple(q for p in parts for q in (p.parts or (p,))))


def chebyshev_nodes(n: int, lo: float, hi: float) -> np.ndarray:
    """The ``n`` Chebyshev nodes of [lo, hi], from ``lo`` up."""
    return 0.5 * (lo + hi) - 0.5 * (hi - lo) * unit_chebyshev_nodes(n)


def spread(n: int, lo_hz: float, hi_hz: float, zeta: float, scale: float = 1.0) -> Shaper:
    """``n`` ZV shapers with zeros at the Chebyshev nodes of [lo_hz, hi_hz] times ``scale``
    (``scale`` > 1 makes the shaper shorter and weaker at the band's low end); n = 0: none."""
    if n == 0:
        return IDENTITY
    return series(zv(f * scale, zeta) for f in chebyshev_nodes(n, lo_hz, hi_hz))


def spread_factor(n: int, lo_hz: float, hi_hz: float, zeta: float, scale: float,
                  s: np.ndarray) -> np.ndarray:
    """:meth:`Shaper.factor` of :func:`spread` without building it: the product of the ZV
    factors ``(e^{s tau} + k) / (1 + k)``."""
    out = np.ones(np.shape(s), dtype=complex)
    if n == 0:
        return out
    k = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
    for f in chebyshev_nodes(n, lo_hz, hi_hz):
        half = 0.5 / (f * scale * math.sqrt(1.0 - zeta * zeta))
        out = out * (np.exp(s * half) + k) / (1.0 + k)
    return out



TAILOR_STEP_S = 0.1        # tailored shapers: impulse times on this grid
TAILOR_DIRECTIONS = 8      # ... each frequency's |factor| bounded by this many half-planes


def tailored(s: np.ndarray, weight: np.ndarray, duration_s: float,
             step_s: float = TAILOR_STEP_S) -> tuple[Shaper, float]:
    """The positive shaper of at most ``duration_s`` (impulses on a grid of about ``step_s``
    over it) that minimises ``max_f weight[f] |factor(s[f])|``, the
    residual a profile whose free oscillation has amplitude ``weight`` at pole ``s`` is left
    with: a matrix game (motion/game.py) over TAILOR_DIRECTIONS half-planes of each
    frequency's factor, whose value bounds ``weight |factor|`` from below by at most
    ``cos(pi / TAILOR_DIRECTIONS)``. Returns the shaper and the weighted maximum it reaches
    on ``s``. Shaped to a profile's own residual (small where its spectrum has zeros) this is
    shorter than a shaper for the band's worst frequency."""
    n = max(1, math.ceil(duration_s / step_s - 1e-9))
    t = np.linspace(0.0, duration_s, n + 1)
    E = weight[:, None] * np.exp(np.asarray(s)[:, None] * (duration_s - t[None, :]))
    theta = np.arange(TAILOR_DIRECTIONS) * (2.0 * math.pi / TAILOR_DIRECTIONS)
    G = (np.exp(-1j * theta)[:, None, None] * E[None]).real.reshape(-1, t.size)
    _, a = game.solve(G)
    keep = a > 1e-12 * a.max()
    times, amp = t[keep] - t[keep][0], a[keep]      # (no empty impulses at either end)
    for arr in (times, amp):
        arr.setflags(write=False)
    S = Shaper(times, amp / amp.sum())
    return S, float(np.max(weight * np.abs(S.factor(s))))

# --------------------------------------------------------------------------------------------
# Convolution of a profile


def _extended(prof: Profile, u: np.ndarray):
    """p, v, a of ``prof`` at times ``u``, continued with zero jerk before 0 and after T."""
    T = prof.duration
    x = prof.at(np.clip(u, 0.0, T))
    p, v, a = x.p.copy(), x.v.copy(), x.a.copy()
    for edge, st, t0 in ((u < 0.0, prof.start, 0.0), (u > T, prof.end, T)):
        du = u[edge] - t0
        p[edge] = st.p + du * (st.v + 0.5 * du * st.a)
        v[edge] = st.v + du * st.a
        a[edge] = st.a
    return p, v, a


def convolve(prof: Profile, shaper: Shaper) -> Profile:
    """The profile ``sum_i amp[i] prof(t - t[i])`` on [0, T + D] (``prof`` continued with zero
    jerk outside [0, T]); it must start with zero acceleration. Every boundary state is
    evaluated directly from the copies (no integration), so the end state is exact to rounding:
    see :func:`shaped_end`. A series of shapers is applied part by part (convolution is
    associative): a series of n two-impulse parts evaluates two copies per boundary n times
    instead of 2^n copies once."""
    if prof.start.a != 0.0:
        raise MotionError("shaping: the profile must start with zero acceleration",
                          quantity="start.a", value=prof.start.a, limit=0.0)
    for part in shaper.parts or (shaper,):
        prof = _convolve(prof, part)
    return prof


def _convolve(prof: Profile, shaper: Shaper) -> Profile:
    if shaper.t.size == 1:
        return prof
    T, D = prof.duration, shaper.duration
    bounds = unique(prof.t[None, :] + shaper.t[:, None])
    bounds = bounds[np.concatenate([[True], np.diff(bounds) > MERGE_S])]
    bounds[-1] = T + D
    mid = 0.5 * (bounds[:-1] + bounds[1:])
    u = mid[:, None] - shaper.t[None, :]
    k = np.clip(np.searchsorted(prof.t, u, side="right") - 1, 0, prof.j.size - 1)
    j = np.where((u > 0.0) & (u < T), prof.j[k], 0.0) @ shaper.amp
    ub = (bounds[:, None] - shaper.t[None, :]).ravel()
    p, v, a = (x.reshape(bounds.size, -1) @ shaper.amp for x in _extended(prof, ub))
    for arr in (bounds, j, p, v, a):
        arr.setflags(write=False)
    return Profile(t=bounds, j=j, p=p, v=v, a=a)


def _within(prof: Profile, limits: Limits) -> tuple[bool, float, float]:
    """Whether a profile keeps |a| <= a_max and |j| <= j_max (1e-9 relative), and its peaks."""
    ex = prof.extrema()
    pa, pj = max(ex.a_max, -ex.a_min), ex.j_abs_max
    ok = pa <= limits.a_max * (1 + 1e-9) and pj <= limits.j_max * (1 + 1e-9)
    return ok, pa, pj


def fastest(plan: Callable[[Limits], Profile], shaper: Shaper, limits: Limits,
            iterations: int = 3) -> tuple[Profile, Profile]:
    """The shortest shaped profile among rigid ones planned by ``plan`` with the acceleration
    and jerk limits raised by as much as the shaper lowers the peaks (its delayed copies overlap
    only partly), keeping the shaped profile within ``limits``; returns it and the rigid
    profile it shapes. The first candidate is the shaped rigid profile at ``limits`` itself,
    always admissible; raised ones that miss the limits (their phases overlap differently)
    are corrected and tried again, never kept."""
    rigid = plan(limits)
    best = convolve(rigid, shaper)
    if shaper.t.size == 1:
        return best, rigid
    ok, pa, pj = _within(best, limits)
    ka = kj = 1.0
    for _ in range(iterations):
        if pa <= 0.0 or pj <= 0.0:
            break
        ka, kj = ka * limits.a_max / pa, kj * limits.j_max / pj
        try:
            raised = plan(Limits(limits.v_max, limits.a_max * ka, limits.j_max * kj))
        except MotionError:
            break
        cand = convolve(raised, shaper)
        ok, pa, pj = _within(cand, limits)
        if ok and cand.duration < best.duration:
            best, rigid = cand, raised
        if ok and abs(pa / limits.a_max - 1) < 1e-6 and abs(pj / limits.j_max - 1) < 1e-6:
            break
    return best, rigid


def shaped_end(end: State, shaper: Shaper) -> State:
    """End state of the shaped profile at T + D from the unshaped end state at T (continued with
    constant acceleration): (p + v (D - c) + a m2 / 2, v + a (D - c), a), c the centroid and m2
    the second moment about D."""
    lag = shaper.duration - shaper.centroid
    return State(end.p + end.v * lag + 0.5 * end.a * shaper.moment2, end.v + end.a * lag, end.a)


def unshaped_target(target: State, shaper: Shaper) -> State:
    """The end state an unshaped profile must reach so that its shaped version ends at
    ``target`` (inverse of :func:`shaped_end`)."""
    lag = shaper.duration - shaper.centroid
    v = target.v - target.a * lag
    return State(target.p - v * lag - 0.5 * target.a * shaper.moment2, v, target.a)


# --------------------------------------------------------------------------------------------
# Residual vibration of a profile


def phasor(prof: Profile, band: Band) -> np.ndarray:
    """``z`` (one complex per frequency) at the end of ``prof`` of the oscillator driven by the
    profile's acceleration (linear within each phase), from rest at its start: exact."""
    s = band.s[:, None]
    h = np.diff(prof.t)[None, :]
    lam = np.exp(s * h)
    g0 = np.where(h > 0, (lam - 1.0) / s, 0.0)
    g1 = np.where(h > 0, (g0 - h) / (s * np.where(h > 0, h, 1.0)), 0.0)
    contrib = -prof.a[None, :-1] * (g0 - g1) - prof.a[None, 1:] * g1
    # What phase k adds decays over the phases after it.
    after = np.ones_like(lam)
    after[:, :-1] = np.cumprod(lam[:, :0:-1], axis=1)[:, ::-1]
    return (contrib * after).sum(axis=1)


def quasi_static(a, band: Band) -> np.ndarray:
    """``z`` of the forced response to a constant acceleration ``a`` (x = -a / w^2, x' = 0):
    shape (F,) for a scalar, (F, 3) for a vector."""
    a = np.asarray(a, dtype=float)
    c = np.conj(band.s) / band.w ** 2
    return c * a if a.ndim == 0 else c[:, None] * a[None, :]


def amplitude(z: np.ndarray, band: Band) -> np.ndarray:
    """Amplitude |x| of the free oscillation with modal state ``z`` (per frequency; ``z`` may
    have a trailing axis of site axes, over which the amplitude is the semi-major axis of the
    ellipse the vector x traces)."""
    z = np.asarray(z)
    wd = band.w_d if z.ndim == 1 else band.w_d[:, None]
    u, w = z.real / wd, z.imag / wd
    if z.ndim == 1:
        return np.hypot(u, w)
    uu, ww, uw = (u * u).sum(-1), (w * w).sum(-1), (u * w).sum(-1)
    return np.sqrt(0.5 * (uu + ww) + np.sqrt((0.5 * (uu - ww)) ** 2 + uw * uw))
