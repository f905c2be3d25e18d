"""Observing paths on the sky and the transitions between them (Yao et al. 2020, Section 3.3).

- Rows of on-the-fly maps: RA rows along lines of constant Dec (small circles), Dec rows along
  lines of constant RA, fixed on the sky while the Earth turns; speed, length and spacing are
  true angles on the sky.
- Observed paths of any ICRS trajectory: ERFA's full transform (``atco13``) at Chebyshev nodes
  only, fitted with derivatives (paths.py), so every sample's feed state is exact to ~1e-15.
- Transitions between two moving states (end of one row, start of the next, which moves with the
  sky while the feed transitions): planned in the gnomonic plane tangent to the focal sphere as
  two jerk-limited axes sharing the acceleration and jerk budgets so that the vector magnitudes
  stay within the limits, as short as those limits allow.
- Multibeam rotation: the equivalent angles of the 19-beam pattern, which repeats every 60 deg
  (the convention itself is in beams.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import erfa
import numpy as np

from . import astrometry as astro
from .. import motion
from ..motion import shaping
from ..errors import InfeasibleError, MotionError
from ..mechanisms.rates import taylor_derivatives
from .paths import ChebyshevPath
from .._arrays import golden_section
from ..plan.timeline import FeedState
from ..units import NS

EPS_SKY = 1e-5          # rad: step for the celestial north/east directions
WL_UM_RADIO = 1e6       # used only if no atmosphere (ERFA ignores wl then)


# --------------------------------------------------------------------------------------------
# ICRS trajectories of the beam centre


@dataclass(frozen=True)
class SkyLine:
    """The beam centre's ICRS position as a function of time: from (ra0, dec0) at ``t0_ns``
    moving at ``ra_rate`` or ``dec_rate`` (rad/s of the coordinate itself). Both zero: fixed.
    ``target`` carries the space motion of a fixed source (None for map rows): its position
    is then the target's at each instant (proper motion applied), not (ra0, dec0)."""

    ra0: float
    dec0: float
    t0_ns: int
    ra_rate: float = 0.0
    dec_rate: float = 0.0
    target: object = None

    def radec(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        if self.target is not None:
            return astro_target(self.target).place_at(t_ns)
        dt = (np.asarray(t_ns, dtype=np.int64) - self.t0_ns) / NS
        return (np.mod(self.ra0 + self.ra_rate * dt, 2 * math.pi), self.dec0 + self.dec_rate * dt)


def offset(ra: float, dec: float, east: float, north: float) -> tuple[float, float]:
    """The point at true angular offsets ``east``, ``north`` (rad) from (ra, dec), along the
    great circles of the tangent plane (gnomonic inverse)."""
    x, y = math.tan(east), math.tan(north)
    # tangent-plane (standard coordinates) to spherical
    d = math.cos(dec) - y * math.sin(dec)
    ra2 = ra + math.atan2(x, d)
    dec2 = math.atan2(math.sin(dec) + y * math.cos(dec), math.hypot(x, d))
    return ra2 % (2 * math.pi), dec2


@dataclass(frozen=True)
class Row:
    """One row of a map: its ICRS start point, rates, duration and index."""

    index: int
    ra0: float
    dec0: float
    ra_rate: float
    dec_rate: float
    duration_s: float

    def line(self, t0_ns: int) -> SkyLine:
        return SkyLine(self.ra0, self.dec0, t0_ns, self.ra_rate, self.dec_rate)

    def end_radec(self) -> tuple[float, float]:
        return (self.ra0 + self.ra_rate * self.duration_s,
                self.dec0 + self.dec_rate * self.duration_s)


def map_rows(ra_c: float, dec_c: float, scan, direction: str | None = None) -> list[Row]:
    """The rows of a map centred on (ra_c, dec_c), in observing order: the first at the lowest
    Dec (RA rows) or lowest RA (Dec rows), scanned towards increasing RA or Dec; zigzag reverses
    every other row, raster scans every row the same way (the fly-back is a transition).
    RA rows: constant Dec, ``speed``/``length`` true angles (dRA cos dec); spacing a Dec step.
    Dec rows: constant RA, spacing dRA cos(dec_c) at the map centre."""
    direction = direction or scan.direction
    rows = []
    n = scan.rows
    for k in range(n):
        off = (k - (n - 1) / 2) * scan.spacing
        sign = -1.0 if (scan.pattern == "zigzag" and k % 2 == 1) else 1.0
        if direction == "ra":
            dec = dec_c + off
            if abs(dec) >= math.pi / 2 - 1e-6:
                raise InfeasibleError("a map row would pass through a celestial pole")
            half = 0.5 * scan.length / math.cos(dec)
            rate = sign * scan.speed / math.cos(dec)
            ra0 = ra_c - sign * half
            rows.append(Row(k, ra0 % (2 * math.pi), dec, rate, 0.0, scan.row_duration_s))
        else:
            ra = ra_c + off / math.cos(dec_c)
            dec0 = dec_c - sign * 0.5 * scan.length
            rows.append(Row(k, ra % (2 * math.pi), dec0, 0.0, sign * scan.speed,
                            scan.row_duration_s))
    return rows


# --------------------------------------------------------------------------------------------
# Observed paths


def atco13_dirs(ra, dec, t_ns, site, eop, atm, target=None) -> np.ndarray:
    """Observed pointing unit vectors (N, 3) with ERFA's full per-sample transform."""
    jd1, jd2 = astro.utc_jd(np.asarray(t_ns, dtype=np.int64))
    pr = pd = px = rv = 0.0
    if target is not None:
        # A fixed source: its catalogue place with space motion, propagated to J2000 (ERFA's
        # epoch); ``ra``, ``dec`` are then that source's.
        ra, dec, pr, pd, px, rv = astro_target(target).at_j2000()
    if atm is None:
        phpa, tc, rh, wl = 0.0, 0.0, 0.0, WL_UM_RADIO
    else:
        phpa, tc, rh, wl = atm.pressure_hpa, atm.temperature_c, atm.humidity, atm.wavelength_um
    aob, zob, *_ = erfa.atco13(ra, dec, pr, pd, px, rv, jd1, jd2, eop.dut1_s, site.longitude,
                               site.latitude, site.height, eop.xp_rad, eop.yp_rad, phpa, tc,
                               rh, wl)
    return np.stack([np.sin(zob) * np.sin(aob), np.sin(zob) * np.cos(aob), np.cos(zob)], 1)


def place_at(t, t_ns: int) -> tuple[float, float]:
    """ICRS (ra, dec) of the request's target ``t`` at the instant ``t_ns``, proper motion
    applied (astrometry.Target.place_at)."""
    ra, dec = astro_target(t).place_at(np.array([t_ns]))
    return float(ra[0]), float(dec[0])


def astro_target(t) -> astro.Target:
    """The request's target as astrometry's Target (mu_alpha* converted to dRA/dt)."""
    if not (t.pm_ra_cosdec or t.pm_dec or t.parallax or t.radial_velocity or t.epoch != 2000.0):
        return astro.Target(t.ra, t.dec)
    return astro.Target.from_pm_ra_cosdec(t.ra, t.dec, t.pm_ra_cosdec, t.pm_dec,
                                          math.degrees(t.parallax) * 3600.0,
                                          t.radial_velocity / 1e3, t.epoch)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def fit_sky(line: SkyLine, t0_ns: int, t1_ns: int, site, eop, atm, frame: bool = False,
            ) -> ChebyshevPath:
    """Chebyshev fit of the observed direction of ``line`` over [t0_ns, t1_ns]; with
    ``frame`` also the observed directions of celestial north and east at the beam centre
    (components 3-5 and 6-8), for position angles on the sky."""

    def f(t_ns):
        ra, dec = line.radec(t_ns)
        s = atco13_dirs(ra, dec, t_ns, site, eop, atm, line.target)
        if not frame:
            return s.T
        sn = atco13_dirs(ra, dec + EPS_SKY, t_ns, site, eop, atm)
        se = atco13_dirs(ra + EPS_SKY / np.cos(dec), dec, t_ns, site, eop, atm)
        # The frame's differences are taken from the same place without space motion (s
        # itself, for a line that has no fixed source).
        s0 = s if line.target is None else atco13_dirs(ra, dec, t_ns, site, eop, atm)
        n = sn - s0
        n = _unit(n - np.sum(n * s, 1)[:, None] * s)
        e = se - s0
        e = e - np.sum(e * s, 1)[:, None] * s - np.sum(e * n, 1)[:, None] * n
        return np.concatenate([s, n, _unit(e)], axis=1).T

    return ChebyshevPath.fit(f, t0_ns, t1_ns)


def position_angle_frame(path: ChebyshevPath, t_ns) -> tuple[np.ndarray, np.ndarray]:
    """Celestial north and east unit vectors (N, 3) at the beam centre (site frame)."""
    v = path.evaluate(t_ns)[0]
    return _unit(v[:, 3:6]), _unit(v[:, 6:9])


# --------------------------------------------------------------------------------------------
# Multibeam rotation


def nearest_equivalent(angle: np.ndarray, current: float, limit: float,
                       period: float = math.radians(60.0)) -> np.ndarray:
    """Shift a continuous angle history by a whole number of pattern periods (the 19-beam
    pattern repeats every 60 deg) so that it stays within +-limit with the least motion from
    ``current``; raises InfeasibleError if no shift fits."""
    a = np.unwrap(angle, period=2 * math.pi)
    best = None
    for k in range(-12, 13):
        b = a + k * period
        if np.max(np.abs(b)) <= limit:
            cost = abs(b[0] - current)
            if best is None or cost < best[0]:
                best = (cost, b)
    if best is None:
        raise InfeasibleError(f"the multibeam angle sweeps {math.degrees(np.ptp(a)):.2f} deg, "
                              f"and no equivalent (modulo 60 deg) stays within +-"
                              f"{math.degrees(limit):g} deg")
    return best[1]


# --------------------------------------------------------------------------------------------
# Transitions between moving states


@dataclass(frozen=True)
class Plane:
    """Gnomonic plane tangent to the sphere of radius r at the unit vector c."""

    c: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    r: float

    @classmethod
    def through(cls, a: np.ndarray, b: np.ndarray, r: float) -> "Plane":
        c = _unit(a + b)
        d = b - a
        d = d - (d @ c) * c
        if np.linalg.norm(d) < 1e-12:
            d = np.cross(c, [0.0, 0.0, 1.0]) if abs(c[2]) < 0.9 else np.cross(c, [1.0, 0, 0])
        e2 = _unit(d)
        return cls(c, np.cross(e2, c), e2, r)

    def project(self, p: np.ndarray) -> np.ndarray:
        pc = p @ self.c
        return self.r * np.stack([p @ self.e1 / pc, p @ self.e2 / pc], axis=1)

    def lift(self, q: np.ndarray) -> np.ndarray:
        v = self.c[None] + (q[:, :1] * self.e1[None] + q[:, 1:2] * self.e2[None]) / self.r
        return self.r * _unit(v)


def _states2d(plane: Plane, fs: FeedState, i: int = 0):
    q0, q1, q2, _ = taylor_derivatives(plane.project, fs.p[i:i + 1], fs.v[i:i + 1],
                                       fs.a[i:i + 1], fs.j[i:i + 1], 1.0)
    return [motion.State(float(q0[0, k]), float(q1[0, k]), float(q2[0, k])) for k in (0, 1)]


@dataclass(frozen=True)
class Transition:
    """Two synchronised axes in a gnomonic plane: the feed's exact state at any time."""

    plane: Plane
    x: motion.Profile
    y: motion.Profile
    beta: float = math.pi / 4     # split of the budgets (x: sin beta, y: cos beta)
    shape: tuple | None = None    # _shape() of the problem it solved (plan_transition)

    @property
    def duration_s(self) -> float:
        return self.x.duration

    def state(self, u: np.ndarray) -> FeedState:
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.duration_s)
        sx, sy = self.x.at(u), self.y.at(u)
        q = np.stack([sx.p, sy.p], 1)
        p, v, a, j = taylor_derivatives(self.plane.lift, q, np.stack([sx.v, sy.v], 1),
                                        np.stack([sx.a, sy.a], 1), np.stack([sx.j, sy.j], 1),
                                        1.0)
        return FeedState(p, v, a, j)


def _split_limits(lim, beta: float, shrink: float):
    vc = lim.speed / math.sqrt(2.0)
    return (motion.Limits(vc, shrink * lim.acceleration * math.sin(beta),
                          shrink * lim.jerk * math.sin(beta)),
            motion.Limits(vc, shrink * lim.acceleration * math.cos(beta),
                          shrink * lim.jerk * math.cos(beta)))


def _sync_time(xa, xb, ya, yb, lx, ly, at_least: float = 0.0) -> float:
    """Smallest duration at or above ``at_least`` that both axes can meet (inf if either
    cannot reach its target at all)."""
    try:
        bx = motion.reachable_durations(xa, xb, lx, axis="x")
        by = motion.reachable_durations(ya, yb, ly, axis="y")
    except MotionError:
        return math.inf
    return motion.common_duration([bx, by], ["x", "y"], at_least)[0]


SPLIT_GRID = 6   # interior points of the coarse scan before the golden section


def _best_split(xa, xb, ya, yb, lim, shrink: float, lo: float = 1e-3,
                hi: float = math.pi / 2 - 1e-3, iterations: int = 10,
                grid: int = 0) -> tuple[float, float]:
    """Split of the acceleration and jerk budgets between the axes (angle beta: x gets
    sin beta, y cos beta, so the vector magnitudes stay within the limits) that gives the
    shortest synchronised duration; returns (duration, beta). See :func:`_minimise_split`:
    the duration can have several minima over the split (the otf-dec example's first
    transition: 23.1 s at the minimum the plain golden section finds, 20.7 s at the
    other)."""
    return _minimise_split(lambda b: _sync_time(xa, xb, ya, yb, *_split_limits(lim, b, shrink)),
                           lo, hi, iterations, grid)


def _minimise_split(cost: Callable[[float], float], lo: float = 1e-3,
                    hi: float = math.pi / 2 - 1e-3, iterations: int = 10,
                    grid: int = 0) -> tuple[float, float]:
    """(cost, beta) at the least ``cost`` over the split beta in [lo, hi]: a golden-section
    search; with ``grid`` > 0 it runs between the neighbours of the best of ``grid`` evenly
    spaced points."""
    if grid > 0:
        pts = [lo + (hi - lo) * (k + 1) / (grid + 1) for k in range(grid)]
        vals = [cost(p) for p in pts]
        k = min(range(grid), key=lambda i: (vals[i], i))
        best = (vals[k], pts[k])
        lo, hi = (pts[k - 1] if k > 0 else lo), (pts[k + 1] if k + 1 < grid else hi)
        return min(_minimise_split(cost, lo, hi, iterations), best)
    x, fx = golden_section(lambda beta: cost(float(beta)), lo, hi, iterations)
    return float(fx), float(x)


SHRINK = 0.995   # budget kept back for the gnomonic mapping's own small accelerations


def _shape(xa, xb, ya, yb) -> tuple:
    """The two-axis problem in the plane: displacements, boundary speeds and accelerations."""
    return (xb.p - xa.p, xa.v, xb.v, xa.a, xb.a), (yb.p - ya.p, ya.v, yb.v, ya.a, yb.a)


def _axes(start: FeedState, end: FeedState, r: float):
    """The gnomonic plane through both feed states and their states on its two axes:
    (plane, xa, xb, ya, yb)."""
    plane = Plane.through(start.p[0], end.p[0], r)
    (xa, ya), (xb, yb) = _states2d(plane, start), _states2d(plane, end)
    return plane, xa, xb, ya, yb


def problem_shape(start: FeedState, end: FeedState, r: float) -> tuple:
    """The two-axis problem of a transition between two feed states, as :func:`alike`
    compares them."""
    return _shape(*_axes(start, end, r)[1:])


def alike(shape: tuple, before: tuple | None, rel: float = 0.02,
          backwards: bool = True) -> bool:
    """True if two transition problems differ by at most ``rel`` in each quantity (with
    floors of 1 mm, 0.1 mm/s, 0.01 mm/s^2), up to the symmetries that leave the best split
    unchanged: mirroring either axis, and (with ``backwards``) running time backwards (the
    limits are symmetric). Zigzag rows alternate direction, so the step from one row to the
    next is the one before run backwards. Mirroring leaves every solution the same up to
    sign, shaped ones too; running backwards does not (a shaper acts on what follows)."""
    if before is None:
        return False
    floors = (1e-3, 1e-4, 1e-4, 1e-5, 1e-5)

    def close(a, b):
        return all(abs(u - v) <= rel * max(abs(u), abs(v)) + f for u, v, f in zip(a, b, floors))

    def mirrored(q):
        return tuple(-v for v in q)

    def run_back(q):
        d, v0, v1, a0, a1 = q
        return (-d, -v1, -v0, a1, a0)

    bx, by = before
    forms = (shape, tuple(run_back(q) for q in shape)) if backwards else (shape,)
    for x, y in forms:
        if (close(x, bx) or close(mirrored(x), bx)) and (close(y, by) or close(mirrored(y), by)):
            return True
    return False


def plan_transition(start: FeedState, target: Callable[[float], FeedState], lim, r: float,
                    what: str, guess_s: float, before: Sequence[Transition] = ()
                    ) -> tuple[Transition, float]:
    """Shortest transition from the feed state ``start`` (arrays of length 1) to the moving
    target ``target(T)`` (the state the next piece has T seconds later) under the feed limits
    ``lim`` (vector magnitudes). Returns the transition and its duration (s).

    ``guess_s`` starts the fixed point over T. ``before``: the latest transitions of the same
    map, newest first. When this one's problem is alike one of them (:func:`alike`; the
    steps between the rows of a map are: a zigzag's every other one), the split is searched
    only near that one's split and then kept while T converges, about 9 motion solves instead
    of 20. A problem alike none of them, a split found at the edge of that bracket, or a
    duration longer than that transition's (the duration has several minima over the split)
    gets the search over the whole range."""
    ends: dict[float, FeedState] = {}

    def end_at(T):       # the target's state T s later, each T evaluated once
        if T not in ends:
            ends[T] = target(T)
        return ends[T]

    like = next((b for b in before if b.shape is not None
                 and alike(problem_shape(start, end_at(b.duration_s), r), b.shape)),
                None)
    beta_guess = like.beta if like is not None else None
    T, beta = (like.duration_s if like is not None else guess_s), None
    shape, below, steps = None, None, []
    for it in range(30):
        _, xa, xb, ya, yb = _axes(start, end_at(T), r)
        shape = _shape(xa, xb, ya, yb)     # kept from the last iteration, at the final T
        if beta is None and beta_guess is not None:
            lo, hi = max(1e-3, beta_guess - 0.05), min(math.pi / 2 - 1e-3, beta_guess + 0.05)
            T_new, beta = _best_split(xa, xb, ya, yb, lim, SHRINK, lo, hi, iterations=5)
            edge = 0.15 * (hi - lo)
            if (beta - lo < edge and lo > 1e-3) or (hi - beta < edge and hi < math.pi / 2 - 1e-3):
                # The best split may lie outside the bracket: search the whole range.
                return plan_transition(start, target, lim, r, what, guess_s)
        elif beta is None:
            # A first look (the end state still belongs to the guessed T, so the landscape
            # over the split is not yet this transition's): the best of a coarse scan.
            T_new, beta = _best_split(xa, xb, ya, yb, lim, SHRINK, iterations=0,
                                      grid=SPLIT_GRID)
        elif it == 1 and beta_guess is None:
            # The search over the whole range, at an end state near the final one.
            T_new, beta = _best_split(xa, xb, ya, yb, lim, SHRINK, iterations=8,
                                      grid=SPLIT_GRID)
        elif it < 3 and beta_guess is None:
            # The target moves little with T: refine the split near the last one.
            T_new, beta = _best_split(xa, xb, ya, yb, lim, SHRINK, max(1e-3, beta - 0.05),
                                      min(math.pi / 2 - 1e-3, beta + 0.05), iterations=4)
        else:
            T_new = _sync_time(xa, xb, ya, yb, *_split_limits(lim, beta, SHRINK))
        if not math.isfinite(T_new):
            raise InfeasibleError(f"the {what} cannot be planned within the feed limits")
        if abs(T_new - T) < 1e-6 * (1 + T):
            T = T_new
            break
        steps.append(T_new - T)
        if _oscillates(steps):
            # T -> (duration the end state at T needs) does not contract here: the target
            # moves so that a longer transition needs less time about as fast as it grows.
            # The fixed point lies between the two; bracket it (settle_duration).
            below, T = min(T, T_new), max(T, T_new)
            break
        T = T_new
    if beta_guess is not None and T > like.duration_s * (1 + 2e-3):
        # Longer than the transition it is alike: the duration has several minima over the
        # split and another one is better here. Plan it with the search over the whole range.
        return plan_transition(start, target, lim, r, what, guess_s)
    T = settle_duration(start, end_at, lim, r, beta, T, below, what)
    return replace(build_transition(start, end_at(T), lim, r, T, beta), shape=shape), T


def _deviation(qa: motion.State, qb: motion.State, T: float, shaper, lim: motion.Limits,
               gain: tuple[float, float] = (1.0, 1.0)):
    """An axis from ``qa`` to ``qb`` in ``T`` s written as qa's own continuation (constant
    acceleration: no jerk, so nothing in the band) plus a deviation d from rest: the end
    state d's unshaped profile must reach so that, convolved with ``shaper``, it ends at the
    remaining difference, and d's limits (what the continuation leaves of the axis's), its
    acceleration and jerk raised by ``gain`` for the unshaped profile (shaping.fastest)."""
    P = qb.p - (qa.p + qa.v * T + 0.5 * qa.a * T * T)
    target = motion.State(P, qb.v - (qa.v + qa.a * T), qb.a - qa.a)
    lim_d = motion.Limits(lim.v_max - abs(qa.v) - abs(qa.a) * T,
                          (lim.a_max - abs(qa.a)) * gain[0], lim.j_max * gain[1])
    return shaping.unshaped_target(target, shaper), lim_d


def _continued(qa: motion.State, d: motion.Profile) -> motion.Profile:
    """qa's constant-acceleration continuation plus the deviation profile ``d`` (again
    piecewise constant in jerk, with d's phases)."""
    t = d.t
    return motion.Profile(t=t, j=d.j, p=qa.p + t * (qa.v + 0.5 * qa.a * t) + d.p,
                          v=qa.v + qa.a * t + d.v, a=qa.a + d.a)


def shaped_duration(start: FeedState, end: FeedState, lim, r: float, T: float, beta: float,
                    shaper, gain: tuple[float, float] = (1.0, 1.0)) -> float:
    """Smallest duration of a shaped transition (the shaper's plus the deviations' own) that
    the end state ``end`` (which the target has ``T`` s after ``start``) allows."""
    _, xa, xb, ya, yb = _axes(start, end, r)
    lx, ly = _split_limits(lim, beta, SHRINK)
    (ux, ldx), (uy, ldy) = (_deviation(xa, xb, T, shaper, lx, gain),
                            _deviation(ya, yb, T, shaper, ly, gain))
    if min(ldx.v_max, ldx.a_max, ldx.j_max, ldy.v_max, ldy.a_max, ldy.j_max) <= 0:
        return math.inf
    rest = motion.State(0.0)
    return shaper.duration + _sync_time(rest, ux, rest, uy, ldx, ldy)


def _shaped_axes(start: FeedState, end: FeedState, lim, r: float, T: float, beta: float,
                 shaper, gain: tuple[float, float] = (1.0, 1.0)):
    """The plane, both axes' shaped profiles of exactly ``T`` s (MotionError if T cannot be
    met) and how far their deviations' peaks reach into d's own acceleration and jerk limits
    (<= 1 within them; more is possible with a ``gain``)."""
    plane, xa, xb, ya, yb = _axes(start, end, r)
    lx, ly = _split_limits(lim, beta, SHRINK)
    axes, reach = [], [0.0, 0.0]
    for qa, qb, la in ((xa, xb, lx), (ya, yb, ly)):
        u, ld = _deviation(qa, qb, T, shaper, la, gain)
        d = shaping.convolve(motion.fixed_duration(motion.State(0.0), u, ld,
                                                   T - shaper.duration, axis="deviation")
                             .profile, shaper)
        ex = d.extrema()
        reach[0] = max(reach[0], max(ex.a_max, -ex.a_min) * gain[0] / ld.a_max)
        reach[1] = max(reach[1], ex.j_abs_max * gain[1] / ld.j_max)
        axes.append(_continued(qa, d))
    return plane, axes, reach


def plan_shaped_transition(start: FeedState, target: Callable[[float], FeedState], lim,
                           r: float, beta: float, shaper, guess_s: float, what: str,
                           near: bool = False, gain: tuple[float, float] | None = None):
    """The shortest transition from ``start`` to the moving ``target`` whose deviation from
    the row it leaves is convolved with ``shaper`` (positive impulses: the limits hold and the
    start stays exact, :func:`_deviation`); returns it, its duration, its budget split and
    the gain on its deviation's limits (for :func:`build_transition`).

    The split is searched again (the deviation must also make up for the row's own motion
    over the longer duration, which moves the best split: otf-dec's fly-back 50 s at the
    rigid transition's, 35 s at its own) at the end state of ``guess_s``, unless ``near``
    (``beta`` was found for another shaper of the same transition). Then the fixed point over
    the duration, and the same with the deviation's limits raised by as much as shaping
    lowers its peaks (shaping.fastest), kept when shorter and within them. With a ``gain``
    (found for an alike transition, at its split ``beta``) only the fixed point with it, if
    that stays within the limits."""
    if gain is not None:
        try:
            got = _settle_shaped(start, target, lim, r, beta, shaper, guess_s, what, gain)
            if max(got[2]) <= 1.0 + 1e-9:
                return got[0], got[1], beta, gain
        except (InfeasibleError, MotionError):
            pass
    if not near:
        end0 = target(guess_s)
        _, beta = _minimise_split(
            lambda b: shaped_duration(start, end0, lim, r, guess_s, b, shaper), iterations=6,
            grid=SPLIT_GRID)
    best = _settle_shaped(start, target, lim, r, beta, shaper, guess_s, what, (1.0, 1.0))
    gain = best_gain = (1.0, 1.0)
    for _ in range(1):
        reach = best[2]
        if reach[0] <= 0 or reach[1] <= 0:
            break
        gain = (gain[0] / reach[0], gain[1] / reach[1])
        try:
            cand = _settle_shaped(start, target, lim, r, beta, shaper, best[1], what, gain)
        except (InfeasibleError, MotionError):
            break
        if max(cand[2]) > 1.0 + 1e-9 or cand[1] >= best[1]:
            break
        best, best_gain = cand, gain
    return best[0], best[1], beta, best_gain


def _settle_shaped(start, target, lim, r, beta, shaper, guess_s, what, gain):
    """The fixed point of :func:`plan_shaped_transition` at one split and gain: (transition,
    duration, reach of its deviations into their limits)."""

    def excess(T):          # how much longer than T the end state at T needs
        need = shaped_duration(start, target(T), lim, r, T, beta, shaper, gain)
        if not math.isfinite(need):
            raise InfeasibleError(f"the {what} cannot be shaped within the feed limits")
        return need - T

    # g(T) = need(T) - T has its root at the fixed point; the plain iteration T <- need(T)
    # contracts by about 0.45 a step, secant steps converge in three or four.
    T0, g0 = guess_s, excess(guess_s)
    T1 = T0 + g0
    g1 = excess(T1)
    for _ in range(12):
        if abs(g1) < 1e-6 * (1 + T1):
            break
        T2 = T1 - g1 * (T1 - T0) / (g1 - g0) if g1 != g0 else T1 + g1
        if not (T2 > 0.5 * T1) or abs(T2 - T1) > 2 * abs(g1) + 1.0:
            T2 = T1 + g1          # the secant went astray: a plain step
        T0, g0, T1 = T1, g1, T2
        g1 = excess(T1)
    # The target moves with T: step up until the end state at T can be met in T.
    T = T1
    for _ in range(8):
        if g1 <= 0:
            plane, axes, reach = _shaped_axes(start, target(T), lim, r, T, beta, shaper, gain)
            return Transition(plane, axes[0], axes[1], beta), T, reach
        T = T + g1 + 1e-6 * (1 + T)
        g1 = excess(T)
    raise InfeasibleError(f"the {what} cannot be shaped within the feed limits: no duration "
                          "reaches the moving target")


def _oscillates(steps: list) -> bool:
    """True once the fixed-point steps alternate in sign without shrinking by half."""
    if len(steps) < 4:
        return False
    a, b = steps[-2], steps[-1]
    return a * b < 0 and abs(b) > 0.5 * abs(a)


SETTLE_TOL_S = 1e-4   # bracket width at which settle_duration stops


def _next_duration(start: FeedState, end: FeedState, lim, r: float, T: float,
                   beta: float) -> float:
    """Smallest duration at or above ``T`` in which both axes (split ``beta``) reach ``end``:
    ``T`` itself when T is reachable; inf when ``end`` cannot be reached at all."""
    _, xa, xb, ya, yb = _axes(start, end, r)
    return _sync_time(xa, xb, ya, yb, *_split_limits(lim, beta, SHRINK), T)


def settle_duration(start: FeedState, target: Callable[[float], FeedState], lim, r: float,
                    beta: float, T: float, below: float | None = None,
                    what: str = "transition") -> float:
    """A duration at or above ``T`` (to SETTLE_TOL_S of the smallest near it) in which the
    transition reaches the state the moving target has *at that duration*: verified at the
    end state of the duration returned, so that a slot of that length can be built exactly.

    ``below``: a duration known to be too short (from the fixed-point iteration), to search
    down to when ``T`` itself works. Raises InfeasibleError when twelve steps up (each at
    least doubling the last) find no duration that works."""

    def next_at(u):
        return _next_duration(start, target(u), lim, r, u, beta)

    lo, hi = below, T
    nxt = next_at(T)
    if nxt != T:
        # Too short for its own end state: step up (at least doubling the step) until a
        # duration works. The first step is at least a quarter of the tolerance: where the
        # slope of T -> (duration needed) is near 1, the shortfall at T is a small part of
        # the way to the duration that works.
        lo, step = T, max(nxt - T, 0.25 * SETTLE_TOL_S)
        hi = T + step
        for _ in range(12):
            nxt = next_at(hi) if math.isfinite(hi) else math.inf
            if nxt == hi or not math.isfinite(nxt):
                break
            lo, step = hi, 2.0 * step
            hi = max(nxt, hi + step)
        if nxt != hi:
            raise InfeasibleError(f"the {what} cannot be planned within the feed limits: no "
                                  f"duration from {T:.3f} s reaches the moving target")
    if lo is None:
        return hi
    while hi - lo > SETTLE_TOL_S:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if next_at(mid) == mid else (mid, hi)
    return hi


def build_transition(start: FeedState, end: FeedState, lim, r: float, T: float,
                     beta: float | None = None, shaper=None,
                     gain: tuple[float, float] = (1.0, 1.0)) -> Transition:
    """The transition of exactly ``T`` s between two feed states (arrays of length 1); with a
    ``shaper`` (not the identity) its deviation from the row it leaves is convolved with it,
    planned with the deviation's limits raised by ``gain``.

    Raises MotionError when an axis cannot meet T (below its minimum or in a blocked
    interval, or a shaped deviation beyond its limits): the duration is never changed here,
    since the caller fixes the segment's slot from it (:func:`settle_duration` finds a
    duration that can be met)."""
    plane, xa, xb, ya, yb = _axes(start, end, r)
    if beta is None:
        beta = _best_split(xa, xb, ya, yb, lim, SHRINK, iterations=8, grid=SPLIT_GRID)[1]
    lx, ly = _split_limits(lim, beta, SHRINK)
    if shaper is not None and shaper.t.size > 1:
        plane, axes, reach = _shaped_axes(start, end, lim, r, T, beta, shaper, gain)
        if max(reach) > 1.0 + 1e-9:
            raise MotionError(f"the shaped transition of {T:.6f} s would take its deviation "
                              f"to {max(reach):.6f} of its limits", quantity="deviation",
                              value=max(reach), limit=1.0)
        return Transition(plane, axes[0], axes[1], beta)
    # Exactly T or not at all (MotionError): the caller has fixed a slot of that length.
    px = motion.fixed_duration(xa, xb, lx, T, axis="x").profile
    py = motion.fixed_duration(ya, yb, ly, T, axis="y").profile
    return Transition(plane, px, py, beta)


def floor_duration(distance: float, lim) -> float:
    """Rest-to-rest time over ``distance`` (m) under the same acceleration and jerk limits
    (and speed), the floor the issue compares transitions against."""
    return motion.min_time(motion.State(0.0), motion.State(distance),
                           motion.Limits.of(lim),
                           axis="floor").profile.duration
