"""The cabin's suspension oscillation along a plan (issue 13), and the shaping that keeps it small.

Model: per site axis the cabin's deviation x from its commanded path obeys
``x'' + 2 zeta w x' + w^2 x = -a(t)``, ``a`` the planned acceleration of the cabin centre, for
every frequency of the configured band (here a grid of FREQUENCIES). The state is carried in
complex modal form ``z = x' - conj(s) x`` per frequency and axis (motion/shaping.py); the
*residual* is the amplitude of the free oscillation that state would leave, the semi-major axis
of the ellipse x traces (it bounds |x| from then on while nothing accelerates the cabin).

A segment's *trace* is its cabin-centre acceleration at instants that include every phase
boundary of its profiles and at most TRACE_STEP_S apart (OBSERVE_STEP_S on observing segments,
whose motion is slow and smooth); between them the acceleration is taken as linear, which is
exact for the feed's piecewise-linear acceleration and leaves the cabin's small rotation terms
to the step.

Budgets (fractions of ``MARGIN * max_residual``; the rest of the limit is kept for the model's
discretisation): at an observation's first data, what comes from before its start segment
(earlier observations, the switch) at most PRE_SHARE, the start segment's own oscillation the
rest; within an observation, each transition keeps the known state of the observation's own
segments plus the decayed bound of what came before within the limit, and leaves room for the
later ones, predicted from its own state in its known phase (plan/observing.py,
``_change_excess``); a termination leaves at most END_SHARE of its own, and a park at most
END_SHARE in all, so that what follows starts from a nearly still cabin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from .._arrays import unique, unique_inverse
from ..errors import MotionError
from ..motion import shaping
from ..motion.profile import Profile
from ..mechanisms.states import mechanism_states
from .timeline import Segment
from ..units import NS

FREQUENCIES = 241          # grid of the band (0.33 mHz apart for 0.12-0.2 Hz)
MARGIN = 0.95              # the planner keeps the modelled residual within this share of the limit
PRE_SHARE = 0.5
# An observation of several pieces (map rows, on/off positions) keeps most of the limit for
# its transitions, which recur: its start segment and what comes before it take less each.
PIECES_PRE_SHARE = 0.25
PIECES_START_SHARE = 0.25
END_SHARE = 0.25
TRACE_STEP_S = 0.25
QUIET_STEP_S = 0.5         # in phases without jerk or acceleration (cruise: the cabin's pose still changes)
OBSERVE_STEP_S = 10.0
ENVELOPE_STEP_S = 1.0      # the envelope is kept about this often outside observing segments
ENVELOPE_EVERY = 4         # ... on every 4th frequency of the band (61 of 241)
CHUNK_POINTS = 2000        # trace points per block of :func:`along`
MAX_ZV = 8                 # longest shaper considered: 8 ZV shapers (about 26 s)
MISS_CAP = 4.0             # choose: largest correction of the predictions by a failed build
# choose: the search gives up when the last STALL_AFTER candidates judged on their traces
# bring the best residual down by less than STALL_GAIN (what is left is a part shaping cannot
# remove, e.g. a cruise across the back-illumination ramp; the caller tries a slower motion).
STALL_AFTER = 3
STALL_GAIN = 0.03
SCALES = tuple(1.0 + 0.05 * k for k in range(11))    # shorter variants of each (1.0-1.5)
# Tailored shapers (:func:`tailored`): designed on every 8th frequency of the band (31 of 241),
# weighted by the rigid segment's residual (at least TAILOR_FLOOR of its peak), at most
# TAILOR_MAX_S long (about MAX_ZV stages); the shortest predicted to meet the budget is
# offered with some longer ones, TAILOR_NEXT_S more.
TAILOR_EVERY = 8
TAILOR_FLOOR = 1e-3
TAILOR_MAX_S = 26.0
TAILOR_NEXT_S = (0.25, 0.5, 1.0)
RETAILOR = 2               # choose: tailor again at most this often, to the state a miss shows
UNSHAPE_MIN = 0.05         # ... divided by the factor where it is at least this of its peak


@dataclass(frozen=True)
class Candidate:
    """A shaper to choose, lasting ``duration_s``: ``n`` ZV stages (0: none) with zeros at the
    band's Chebyshev nodes times ``scale`` (:func:`fastplan_cli.motion.shaping.spread`), or,
    with ``impulses`` (times, amplitudes), a shaper tailored to one segment's own residual
    (:func:`tailored`; ``n`` its number of impulses less one)."""

    duration_s: float
    n: int
    scale: float
    impulses: tuple[tuple[float, ...], tuple[float, ...]] | None = None


@dataclass(frozen=True)
class Model:
    """The resolved model: its band grid, the limit, and the shapers to choose from (sorted by
    duration, the first one no shaping)."""

    lo_hz: float
    hi_hz: float
    zeta: float
    max_residual: float
    band: shaping.Band
    candidates: tuple[Candidate, ...]
    factors: np.ndarray        # (C, F) each candidate's factor over the band

    @classmethod
    def build(cls, lo_hz: float, hi_hz: float, zeta: float, max_residual: float) -> "Model":
        band = shaping.Band.grid(lo_hz, hi_hz, zeta, FREQUENCIES)
        cands = {(0, 1.0): 0.0}
        for n in range(1, MAX_ZV + 1):
            nodes = shaping.chebyshev_nodes(n, lo_hz, hi_hz)
            for c in SCALES:
                cands[(n, c)] = float(np.sum(0.5 / (nodes * c * math.sqrt(1 - zeta ** 2))))
        ordered = sorted((Candidate(d, n, c) for (n, c), d in cands.items()),
                         key=lambda k: (k.duration_s, k.n, k.scale))
        factors = np.stack([shaping.spread_factor(c.n, lo_hz, hi_hz, zeta, c.scale, band.s)
                            for c in ordered])
        factors.setflags(write=False)
        return cls(lo_hz, hi_hz, zeta, max_residual, band, tuple(ordered), factors)

    @property
    def limit(self) -> float:
        """What the planner allows itself (m)."""
        return MARGIN * self.max_residual

    def shaper(self, c: Candidate) -> shaping.Shaper:
        if c.impulses is not None:
            t, amp = (np.array(x) for x in c.impulses)
            for arr in (t, amp):
                arr.setflags(write=False)
            return shaping.Shaper(t, amp)
        return shaping.spread(c.n, self.lo_hz, self.hi_hz, self.zeta, c.scale)

    def decay(self, z: np.ndarray, dt_s) -> np.ndarray:
        """The free evolution of a state (F, 3) over ``dt_s`` seconds; with an array of C
        durations, C states (C, F, 3)."""
        dt = np.asarray(dt_s, dtype=float)
        return z * np.exp(self.band.s * dt[..., None])[..., None]

    def decay_factor(self, dt_s) -> np.ndarray:
        """How much an amplitude shrinks over ``dt_s``: (F,), or (C, F) for C durations."""
        dt = np.maximum(np.asarray(dt_s, dtype=float), 0.0)
        return np.exp(-self.zeta * self.band.w * dt[..., None])

    def residual(self, z: np.ndarray) -> np.ndarray:
        """Amplitude per frequency (F,), m."""
        return shaping.amplitude(z, self.band)

    def zero(self) -> np.ndarray:
        return np.zeros((self.band.f_hz.size, 3), dtype=complex)


# --------------------------------------------------------------------------------------------
# Traces


@dataclass(frozen=True)
class Trace:
    """Cabin-centre acceleration ``a`` (N, 3, m/s^2) at ``t`` (N,, s from the segment's start,
    first 0, last its duration); linear in between."""

    t: np.ndarray
    a: np.ndarray
    z: np.ndarray | None = None    # its contribution on the model's band, once computed


def instants(duration_s: float, profiles: Sequence[Profile] = (), offsets: Sequence[float] = (),
             step_s: float = TRACE_STEP_S) -> np.ndarray:
    """0, the duration, every phase boundary of ``profiles`` (each starting ``offsets[i]`` s
    after the segment's start, default 0), and enough points between that no step exceeds
    ``step_s`` (QUIET_STEP_S where no profile has jerk or acceleration)."""
    T = float(duration_s)
    knots = [np.array([0.0, T])]
    busy = []
    for k, prof in enumerate(profiles):
        off = offsets[k] if k < len(offsets) else 0.0
        knots.append(np.clip(prof.t + off, 0.0, T))
        quiet = (prof.j == 0.0) & (prof.a[:-1] == 0.0) & (prof.a[1:] == 0.0)
        busy.append((prof.t[:-1][~quiet] + off, prof.t[1:][~quiet] + off))
    b = unique(np.concatenate(knots))
    b = b[np.concatenate([[True], np.diff(b) > 1e-9])]
    b[-1] = T
    mid = 0.5 * (b[:-1] + b[1:])
    active = np.ones(mid.size, dtype=bool) if not profiles else np.zeros(mid.size, dtype=bool)
    for s, e in busy:
        k = np.searchsorted(s, mid, side="right") - 1      # the busy phase starting last
        active |= (k >= 0) & (e[np.clip(k, 0, None)] >= mid) if s.size else False
    step = np.where(active, step_s, QUIET_STEP_S)
    n = np.maximum(1, np.ceil(np.diff(b) / step - 1e-9).astype(int))
    # n points in each interval (lo, hi]: lo + (hi - lo) k / n, k = 1..n
    owner = np.repeat(np.arange(mid.size), n)
    k = np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n) + 1
    t = np.concatenate([b[:1], b[owner] + np.diff(b)[owner] * k / n[owner]])
    t[-1] = T
    return t


def trace(seg: Segment, t_s: np.ndarray, config, rule, states: bool = False):
    """The segment's cabin-centre acceleration at ``t_s`` (s from its start), by inverse
    kinematics of the feed's exact state (mechanisms/states.py); with ``states`` also the feed
    states and mechanism states computed on the way (with the config's masses, for limit
    checks on the same samples)."""
    t_ns = seg.start_ns + np.round(np.asarray(t_s) * NS).astype(np.int64)
    fs = seg.feed.at(t_ns)
    ms = mechanism_states(fs.p, fs.v, fs.a, fs.j, config.geometry, rule,
                          config.masses if states else None)
    tr = Trace((t_ns - seg.start_ns) / NS, ms.cabin_accel)
    return (tr, fs, ms) if states else tr


def still(duration_s: float) -> Trace:
    """A segment at rest (a hold)."""
    return Trace(np.array([0.0, float(duration_s)]), np.zeros((2, 3)))


def _steps(tr: Trace, band: shaping.Band):
    """Per step k (t_k to t_k+1): lambda = e^{s h} and the weights c0, c1 (each (F, K)) of the
    state the step adds from rest, c0 a_k + c1 a_k+1 (first-order hold of the acceleration).
    The exponentials are taken once per distinct step length (a trace's steps are uniform
    between its knots)."""
    h = np.diff(tr.t)
    hu, idx = unique_inverse(np.round(h, 12))
    s = band.s[:, None]
    lam = np.exp(s * hu[None, :])
    safe = np.where(hu > 0, hu, 1.0)[None, :]
    g0 = np.where(hu > 0, (lam - 1.0) / s, 0.0)
    g1 = np.where(hu > 0, (g0 - hu[None, :]) / (s * safe), 0.0)
    return lam[:, idx], (g1 - g0)[:, idx], -g1[:, idx]


def contribution(tr: Trace, model: Model) -> np.ndarray:
    """State (F, 3) at the trace's end from a still cabin at its start."""
    if tr.z is not None and tr.z.shape[0] == model.band.f_hz.size:
        return tr.z
    if tr.t.size < 2 or not np.any(tr.a):
        return model.zero()
    lam, c0, c1 = _steps(tr, model.band)
    # What step k adds decays over the steps after it: the reversed cumulative product.
    after = np.ones_like(lam)
    after[:, :-1] = np.cumprod(lam[:, :0:-1], axis=1)[:, ::-1]
    w = np.zeros((lam.shape[0], tr.t.size), dtype=complex)
    w[:, :-1] = after * c0
    w[:, 1:] += after * c1
    # einsum's own loop, not BLAS: a BLAS product's summation order depends on how many
    # threads it runs on, and a plan must not depend on the machine's core count.
    return (np.einsum("fn,nc->fc", w.real, tr.a)
            + 1j * np.einsum("fn,nc->fc", w.imag, tr.a))


MAX_DECAY = 300.0          # largest zeta w t within one block of :func:`along` (e^-300)


def _blocks(t: np.ndarray, rate: float):
    """Index ranges [k0, k1] of at most CHUNK_POINTS steps and a decay of at most MAX_DECAY."""
    k0, n = 0, t.size - 1
    while k0 < n:
        k1 = min(n, k0 + CHUNK_POINTS)
        while k1 > k0 + 1 and rate * (t[k1] - t[k0]) > MAX_DECAY:
            k1 = k0 + (k1 - k0) // 2
        yield k0, k1
        k0 = k1


def along(tr: Trace, z0: np.ndarray, model: Model, every_s: float = 0.0
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The residual (max over the band, m) from state ``z0`` at the trace's start: at its first
    and last points and at the first point of every ``every_s`` seconds between (every point
    for 0); returns those points' indices, the residuals and the state at the end."""
    t = tr.t
    pick = np.ones(t.size, dtype=bool)
    if every_s > 0 and t.size > 2:
        bins = np.floor(t / every_s)
        pick[1:] = bins[1:] != bins[:-1]
        pick[-1] = True
    out = [model.residual(z0).max(keepdims=True)]
    z = z0
    rate = model.zeta * float(model.band.w.max())
    for k0, k1 in _blocks(t, rate):
        a = tr.a[k0:k1 + 1]
        lam, c0, c1 = _steps(Trace(t[k0:k1 + 1], a), model.band)
        b = c0[:, :, None] * a[None, :-1] + c1[:, :, None] * a[None, 1:]
        # z_k = P_k (z0 + sum_{m<k} b_m / P_{m+1}), P_k the product of the first k lambdas;
        # each block decays by at most e^-MAX_DECAY, so P stays far from underflow.
        P = np.cumprod(lam, axis=1)
        zk = P[:, :, None] * (z[:, None, :] + np.cumsum(b / P[:, :, None], axis=1))
        sel = pick[k0 + 1:k1 + 1]
        if np.any(sel):
            out.append(shaping.amplitude(np.moveaxis(zk[:, sel], 1, 0), model.band).max(axis=1))
        z = zk[:, -1, :]
    return np.nonzero(pick)[0], np.concatenate(out), z


# --------------------------------------------------------------------------------------------
# Choosing a shaper


@dataclass(frozen=True)
class Shaped:
    """A segment as planned with a shaper, its trace and the state it adds."""

    segment: Segment
    trace: Trace
    z: np.ndarray              # (F, 3) at its end, from a still cabin at its start
    candidate: Candidate


@dataclass(frozen=True)
class Built:
    """A candidate's shaped motion before its trace is taken: ``profile``, the profile whose
    acceleration dominates the cabin's (path parameter, time warp; None if there is none),
    ``finish()``, which makes the segment and its kinematic trace (None if it cannot be made),
    and ``admit(segment, trace)``, which checks the segment against every mechanism limit (with
    the config's masses: the ropes' statics, which cost more than the trace) and returns it,
    a stretched version of it with its trace, or None if none is admissible."""

    profile: Profile | None
    finish: Callable[[], "tuple[Segment, Trace] | None"]
    rigid: Profile | None = None   # the profile ``profile`` convolves (its phasor is cheaper)
    admit: Callable[[Segment, Trace], "tuple[Segment, Trace] | None"] | None = None


def _predicted(model: Model, z0: np.ndarray, r0: np.ndarray | None, built: Built,
               f: np.ndarray) -> np.ndarray:
    """The state a candidate should add: the rigid segment's state times what shaping did to
    the dominant profile's own phasor (which also sees the rigid part the shaped profile was
    sped up by, shaping.fastest); the shaper's factor where that phasor is too small to
    divide by."""
    if r0 is None or built.profile is None:
        return f[:, None] * z0
    # Convolution multiplies the phasor of a profile that ends at rest or at constant speed by
    # the shaper's factor (shaping.phasor).
    r1 = f * shaping.phasor(built.rigid, model.band) if built.rigid is not None else \
        shaping.phasor(built.profile, model.band)
    big = np.abs(r0) > 1e-3 * np.abs(r0).max()
    ratio = np.where(big, r1 / np.where(big, r0, 1.0), f)
    return ratio[:, None] * z0


def choose(model: Model, rigid: tuple[Segment, Trace, Profile | None],
           build: Callable[[Candidate], Built | None],
           excess: Callable[[float, np.ndarray], float],
           hint: Candidate | None = None, stall: bool = False, tailor: bool = False
           ) -> tuple[Shaped, Shaped]:
    """The shortest shaping of a segment that meets its budget, and the rigid segment.

    ``rigid``: the segment as planned for a rigid cabin, its trace and dominant profile;
    ``build(candidate)`` plans the segment with that shaper (None if it cannot);
    ``excess(duration_s, z)`` is the worst ratio of the modelled residual to the segment's
    budget (<= 1 meets it) when the segment lasts ``duration_s`` and adds state ``z``.
    Candidates are tried in order of duration; one whose predicted residual misses the budget
    is skipped before its trace is taken (first by the shaper's factor alone, then by
    :func:`_predicted`); one whose trace is taken is judged on it, and checked against the
    mechanism limits (``Built.admit``) only once it meets the budget. ``hint``: a candidate to
    try first (what an alike segment before took), kept if it meets the budget. Raises
    NoShaper when none meets the budget, or, with ``stall`` (the caller has a gentler motion
    to try next), once the last STALL_AFTER judged bring the best excess down by less than
    STALL_GAIN (stronger shapers would not remove what is left). ``tailor``: shapers tailored
    to the rigid segment's own residual (:func:`tailored`) are candidates too, and one that
    misses its budget is followed, RETAILOR times at most, by ones tailored to the rigid state
    its miss shows (:func:`_unshaped`). The caller asks for them for on/off changes, where
    they are shorter. (A start's rigid part is sped up most by the family's many small
    impulses, and a map transition's deviation, planned again for the shaper's lag, changes
    so much that tailored shapers there missed their predictions by 2-4.7 times, and ended
    later than the family's when tailored again.)"""
    seg0, tr0, p0 = rigid
    z0 = contribution(tr0, model)
    first = Shaped(seg0, replace(tr0, z=z0), z0, model.candidates[0])
    e0 = excess(seg0.duration_s, z0)
    if e0 <= 1.0:
        return first, first
    best = None

    def judged(b: Built, cand: Candidate):
        """The candidate's excess and its shaped segment (None if it cannot be made), the
        mechanism limits checked only once it meets its budget (a stretch is judged again)."""
        made = b.finish()
        if made is None:
            return None
        seg, tr = made
        z = contribution(tr, model)
        e = excess(seg.duration_s, z)
        if e <= 1.0 and b.admit is not None:
            ok = b.admit(seg, tr)
            if ok is None:
                return None
            if ok[0] is not seg:
                seg, tr = ok
                z = contribution(tr, model)
                e = excess(seg.duration_s, z)
        return e, Shaped(seg, replace(tr, z=z), z, cand)

    if hint is not None and hint.n > 0:
        b = build(hint)
        best = judged(b, hint) if b is not None else None
        if best is not None and best[0] <= 1.0:
            return best[1], first
    r0 = None if p0 is None else shaping.phasor(p0, model.band)
    # Every candidate's residual predicted at once by its factor alone (excess takes a
    # leading candidate axis), then how much worse than predicted the last one built turned
    # out (the factor misses what else changes with it, e.g. a transition's deviation).
    durations = np.array([c.duration_s for c in model.candidates[1:]])
    guesses = excess(seg0.duration_s + durations, model.factors[1:, :, None] * z0[None])
    # With ``tailor``, beside the family shapers tailored to this segment's own residual, in
    # duration order; each entry (candidate, factor, guess, the rigid state it shapes).
    queue = sorted([*((c, f, g, z0) for c, f, g in zip(model.candidates[1:], model.factors[1:],
                                                       guesses)),
                    *((c, f, g, z0) for c, f, g in (tailored(model, z0, seg0.duration_s, excess)
                                                    if tailor else ()))],
                   key=lambda k: k[0].duration_s)
    # How much worse than predicted each kind turned out: a tailored shaper is fitted to the
    # rigid segment's spectrum and misses by more where the shaped one's differs (its rigid
    # part sped up), which says nothing of the family's.
    miss = {False: 1.0, True: 1.0}
    tried: list[float] = []     # the excess of each family candidate judged on its trace
    rounds, k = 0, 0
    while k < len(queue):
        cand, f, guess, base = queue[k]
        k += 1
        own = cand.impulses is not None
        if guess * miss[own] > 1.0 or cand == hint:
            continue
        b = build(cand)
        if b is None:
            continue
        T = b.profile.duration if b.profile is not None else seg0.duration_s + cand.duration_s
        if excess(T, _predicted(model, base, r0, b, f)) * \
                (miss[own] if b.profile is None else 1.0) > 1.0:
            continue
        got = judged(b, cand)
        if got is None:
            continue
        e = got[0]
        if best is None or e < best[0]:
            best = got
        if e <= 1.0:
            return got[1], first
        if own and rounds < RETAILOR:
            # Tailor again, to the rigid part this shaper turned out to convolve (a change's
            # deviation is planned again for the shaper's lag, which moves its spectrum).
            rounds += 1
            est = _unshaped(model, got[1].z, f, base)
            rest = [q for q in queue[k:] if q[0].impulses is None]
            rest += [(c, f_, g, est) for c, f_, g in
                     tailored(model, est, seg0.duration_s, excess)]
            queue = queue[:k] + sorted(rest, key=lambda q: q[0].duration_s)
            continue
        if guess > 0:
            # (capped: a part shaping cannot remove must not rule out every stronger shaper)
            miss[own] = min(MISS_CAP, max(miss[own], e / guess))
        if own:             # (alike ones, not stronger: they say nothing of a stall)
            continue
        tried.append(e)
        if stall and len(tried) > STALL_AFTER and \
                min(tried[-STALL_AFTER:]) > (1.0 - STALL_GAIN) * min(tried[:-STALL_AFTER]):
            break
    worst = best[0] if best else e0
    raise NoShaper(f"no shaper of up to {MAX_ZV} ZV stages keeps the modelled residual within "
                   f"its budget (the closest reaches {worst:.3g} times it)")


def _unshaped(model: Model, z: np.ndarray, f: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The rigid state a shaped one ``z`` was made from, were it the shaper's factor ``f``
    times it: ``z / f`` where ``|f|`` is at least UNSHAPE_MIN of its peak; where the shaper
    nearly nulls a frequency, the state ``base`` it was designed for, scaled up to explain
    what is left there."""
    mag = np.abs(f)
    ok = mag >= UNSHAPE_MIN * mag.max()
    est = np.where(ok[:, None], z / np.where(ok, f, 1.0)[:, None], base)
    have = model.residual(base)
    need = model.residual(z) / (UNSHAPE_MIN * mag.max())
    scale = np.where(~ok & (have > 0), np.maximum(1.0, need / np.where(have > 0, have, 1.0)),
                     1.0)
    return est * scale[:, None]


def tailored(model: Model, z0: np.ndarray, rigid_s: float,
             excess: Callable[[float, np.ndarray], float]) -> list[tuple]:
    """Shapers designed for one segment (motion/shaping.tailored): the shortest positive
    shaper, impulses on a TAILOR_STEP_S grid, that minimises the residual the rigid segment's
    state ``z0`` would be left with, frequency by frequency (a rigid profile's own spectrum
    leaves most of its residual at some frequencies of the band and little at others; the
    family attenuates the whole band alike), designed on every TAILOR_EVERY-th frequency of the
    band with weights of at least TAILOR_FLOOR of the peak. Returns (candidate, factor over
    the band, predicted excess) for the shortest whose prediction meets the budget (the
    prediction falls with the duration: found by bisection on the grid) and TAILOR_NEXT_S
    longer ones, none beyond TAILOR_MAX_S; none if even that one's prediction misses."""
    w = model.residual(z0)
    top = float(w.max())
    if not top > 0.0:
        return []
    w = np.maximum(w / top, TAILOR_FLOOR)[::TAILOR_EVERY]
    s = model.band.s[::TAILOR_EVERY]
    made: dict[int, tuple] = {}

    def design(k: int) -> tuple:
        if k not in made:
            S = shaping.tailored(s, w, k * shaping.TAILOR_STEP_S)[0]
            f = S.factor(model.band.s)
            cand = Candidate(S.duration, S.t.size - 1, 1.0,
                             (tuple(S.t.tolist()), tuple(S.amp.tolist())))
            made[k] = (cand, f, float(excess(rigid_s + S.duration, f[:, None] * z0)))
        return made[k]

    last = round(TAILOR_MAX_S / shaping.TAILOR_STEP_S)
    try:
        if design(last)[2] > 1.0:
            return []
        lo, hi = 0, last                   # design(hi) is predicted to meet the budget
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if design(mid)[2] <= 1.0 else (mid, hi)
        ks = [hi] + [hi + round(d / shaping.TAILOR_STEP_S) for d in TAILOR_NEXT_S]
        return [design(k) for k in ks if k <= last]
    except MotionError:            # a game out of pivots (not seen): the family alone
        return []


class NoShaper(ValueError):
    """No candidate of the family meets a segment's budget (:func:`choose`)."""


def worst_ratio(got: np.ndarray, allowed: np.ndarray):
    """max over the band (the last axis) of got / allowed (inf where nothing is allowed): a
    float, or one per candidate when ``got`` has a leading axis."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(allowed > 0, got / np.where(allowed > 0, allowed, 1.0), np.inf)
    worst = np.max(np.where(got > 0, r, 0.0), axis=-1)
    return float(worst) if np.ndim(worst) == 0 else worst


@dataclass(frozen=True)
class Budget:
    """What one segment may leave: ``excess(duration_s, z)`` (see :func:`choose`)."""

    model: Model
    excess: Callable[[float, np.ndarray], float]

    def choose(self, rigid, build, what: str, hint: Candidate | None = None) -> Shaped:
        try:
            return choose(self.model, rigid, build, self.excess, hint)[0]
        except NoShaper as exc:
            raise self.infeasible(what, exc, rigid[0].observation) from None

    def infeasible(self, what: str, exc: NoShaper, observation: str):
        from ..errors import InfeasibleError
        return InfeasibleError(f"{what}: {exc}; allow a larger vibration.max_residual (request "
                               "or config) or plan with vibration: off", observation=observation,
                               mechanism="cabin", quantity="residual oscillation",
                               limit=self.model.max_residual)


def own_budget(model: Model, share: float) -> Budget:
    """A segment whose own oscillation may be at most ``share`` of the limit at its end."""
    allowed = np.full(model.band.f_hz.size, share * model.limit)
    return Budget(model, lambda T, z: worst_ratio(model.residual(z), allowed))


@dataclass(frozen=True)
class SwitchBudget:
    """A switch's legs, shaped one after the other: the state ``z`` at the next leg's start
    (what came before the switch and the legs so far), the amplitude ``carried`` of what came
    before the switch (at its start), and what may be left at the check instant (``allowed``,
    per frequency), at least ``rest_s`` after the switch ends (the start segment that follows;
    0 for a park). Leg i of m may bring the residual to what is carried (decayed) plus
    (i + 1) / m of the room left. Without ``phase_known`` (the switch may start later than
    planned, after a hold of unknown length) ``z`` holds the legs' own state and what came
    before counts by its amplitude alone."""

    model: Model
    z: np.ndarray
    carried: np.ndarray
    allowed: np.ndarray
    rest_s: float
    phase_known: bool = True

    @classmethod
    def at(cls, model: Model, z: np.ndarray, allowed: np.ndarray, rest_s: float,
           phase_known: bool = True) -> "SwitchBudget":
        return cls(model, z if phase_known else model.zero(), model.residual(z), allowed,
                   rest_s, phase_known)

    def leg(self, i: int, m: int, elapsed_s: float, later_s: float) -> Budget:
        """Budget of leg ``i`` of ``m``, starting ``elapsed_s`` after the switch's start, the
        legs after it lasting at least ``later_s``."""
        model, z0 = self.model, self.z
        rest = later_s + self.rest_s

        def excess(T, z):
            c = self.carried * model.decay_factor(elapsed_s + T + rest)
            allow = c + (self.allowed - c) * (i + 1) / m
            got = model.residual(model.decay(z0, T) + z) * model.decay_factor(rest)
            if not self.phase_known:
                got = got + c
            return worst_ratio(got, allow)
        return Budget(model, excess)

    def after(self, seg: Segment) -> "SwitchBudget":
        z = self.model.decay(self.z, seg.duration_s)
        if seg.trace is not None:
            z = z + contribution(seg.trace, self.model)
        return replace(self, z=z)


# --------------------------------------------------------------------------------------------
# Following the state through a plan


def segment_trace(seg: Segment, config, rule) -> Trace:
    """The trace a segment was shaped with, or one made for it: none for a hold (at rest),
    every OBSERVE_STEP_S on observing segments, every TRACE_STEP_S on others."""
    if seg.trace is not None:
        return seg.trace
    if seg.kind == "hold":
        return still(seg.duration_s)
    step = OBSERVE_STEP_S if seg.kind == "observe" else TRACE_STEP_S
    return trace(seg, instants(seg.duration_s, step_s=step), config, rule)


@dataclass(frozen=True)
class Residuals:
    """The modelled residual along a whole plan: ``envelope`` (m, the largest over the band)
    at ``t_ns``, increasing; per segment the residual at its end (m) and, for observing
    segments, the largest while it lasts with its instant."""

    t_ns: np.ndarray
    envelope: np.ndarray
    at_end: tuple[float, ...]
    worst: tuple[tuple[float, int] | None, ...]
    max_residual: float

    def at(self, t_ns: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(t_ns, dtype=float), self.t_ns.astype(float), self.envelope)


class Follow:
    """The model's state carried through segments in order (from a still cabin)."""

    def __init__(self, model: Model, config, rule):
        self.model, self.config, self.rule = model, config, rule
        # Outside observing segments the envelope is only shown (plot, /vibration): every
        # ENVELOPE_EVERY-th frequency of the band there, the end state on all of them.
        band = shaping.Band(model.band.f_hz[::ENVELOPE_EVERY], model.zeta)
        self.coarse = replace(model, band=band, factors=model.factors[:, ::ENVELOPE_EVERY])
        self.z = model.zero()
        self._t: list[np.ndarray] = []
        self._env: list[np.ndarray] = []
        self._end: list[float] = []
        self._worst: list = []

    def add(self, seg: Segment) -> None:
        tr = segment_trace(seg, self.config, self.rule)
        if seg.kind == "observe":
            idx, env, self.z = along(tr, self.z, self.model)
        else:
            idx, env, _ = along(tr, self.z[::ENVELOPE_EVERY], self.coarse, ENVELOPE_STEP_S)
            env[0], z = self.model.residual(self.z).max(), self.model.decay(self.z, tr.t[-1])
            self.z = z + contribution(tr, self.model)
            env[-1] = self.model.residual(self.z).max()
        t = seg.start_ns + np.round(tr.t[idx] * NS).astype(np.int64)
        k = 1 if self._t else 0
        self._t.append(t[k:])
        self._env.append(env[k:])
        self._end.append(float(env[-1]))
        if seg.kind == "observe":
            i = int(np.argmax(env))
            self._worst.append((float(env[i]), int(t[i])))
        else:
            self._worst.append(None)

    def extend(self, segments: Sequence[Segment]) -> np.ndarray:
        """Follow the segments of ``segments`` not yet followed (a list that only grows);
        returns the state after them."""
        for seg in segments[len(self._end):]:
            self.add(seg)
        return self.z

    def result(self, segments: Sequence[Segment] = ()) -> Residuals:
        """The residuals along the segments followed (and those of ``segments`` not yet)."""
        self.extend(segments)
        t = np.concatenate(self._t) if self._t else np.zeros(0, dtype=np.int64)
        env = np.concatenate(self._env) if self._env else np.zeros(0)
        # Make the instants strictly increasing (a segment's first point may share its
        # predecessor's last instant to the nanosecond).
        keep = np.concatenate([[True], np.diff(t) > 0]) if t.size else np.zeros(0, bool)
        return Residuals(t[keep], env[keep], tuple(self._end), tuple(self._worst),
                         self.model.max_residual)


def summary_json(model: Model, segments: Sequence[Segment], res: Residuals) -> str:
    """The ``vibration`` metadata record (docs/output-format.md): the model, per segment its
    duration, the rigid duration it would have had and the residual at its end, per
    observation the largest residual while observing and when."""
    import json
    segs, worst = [], {}
    for seg, end, w in zip(segments, res.at_end, res.worst):
        segs.append({"kind": seg.kind, "observation": seg.observation, "start_ns": seg.start_ns,
                     "duration_s": seg.duration_s,
                     "rigid_s": float(seg.info.get("rigid_s", seg.duration_s)),
                     "residual_m": end})
        if w is not None and (seg.observation not in worst or w[0] > worst[seg.observation][0]):
            worst[seg.observation] = w
    obs = [{"name": k, "worst_residual_m": v[0], "at_ns": v[1]} for k, v in worst.items()]
    return json.dumps({"band_hz": [model.lo_hz, model.hi_hz], "damping_ratio": model.zeta,
                       "max_residual_m": model.max_residual, "frequencies": int(model.band.f_hz.size),
                       "segments": segs, "observations": obs}, sort_keys=True,
                      separators=(",", ":"))


@dataclass(frozen=True)
class Known:
    """The modelled state ``z`` of an observation's own segments so far (from a still cabin
    before its start segment) and the trace of the last one added."""

    model: Model
    z: np.ndarray
    last: Trace | None = None

    @classmethod
    def at(cls, model: Model) -> "Known":
        return cls(model, model.zero())

    def through(self, seg: Segment, config, rule) -> "Known":
        tr = segment_trace(seg, config, rule)
        z = contribution(tr, self.model)
        return Known(self.model, self.model.decay(self.z, seg.duration_s) + z, replace(tr, z=z))
