"""Stages of a plan (Yao et al. 2020, Section 3, Fig. 5): the start, termination, source-switch
(straight line, then focal surface) and hold segments that join the observing segments (which
observing.py builds).

A stage takes values (positions, paths, limits, the config) and returns :class:`Segment` s whose
evaluators give the feed's exact state at any instant. Every mechanism that moves with the feed
(cabin tilt, A-B angles, cable lengths) is derived from the feed's pose by inverse kinematics;
Eq. (10) therefore becomes: start from the largest of the minimum times of the feed path and of
each mechanism's own change, plan the feed path to that duration, derive the mechanisms, and
stretch the duration until every derived rate, acceleration and jerk is inside its limit on a
dense sampling. The multibeam angle is free and is planned as its own axis to the same duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .. import motion
from ..input import limits
from ..input.config import AxisLimits, Config, MechanismLimits
from ..errors import InfeasibleError
from ..mechanisms import chain, statics
from ..mechanisms.states import STENCIL_S, mechanism_states
from ..mechanisms.rotations import rotation_angle
from ..motion import shaping
from . import vibration
from .timeline import LIMIT_SET, FeedState, Segment
from ..units import NS, beyond
from .evaluators import (PathFeed, PathMove, Rest, TimeWarp, along, angle_eval, shifted,
                         tau_samples, warped)

CHECK_STEP_S = 0.25      # sampling of the duration search's limit checks
MARGIN = 0.995           # the search keeps derived peaks below this fraction of each limit
OBS_MARGIN_S = 600.0     # the sky path is fitted this far beyond each observation


def mechanism_limits(lim: MechanismLimits) -> motion.Limits:
    return motion.Limits.of(lim.limits)


def ceil_ns(t_s: float) -> int:
    return int(math.ceil(t_s * NS - 1e-3))


def check_slot(what: str, profile_s: float, start_ns: int, end_ns: int) -> None:
    """A segment's motion must last as long as its slot (to the 1 ns of rounding a slot has):
    a profile that outlasts its slot would leave the feed short of the next segment's start
    (a jump), one that ends early would hold a moving state. Raises RuntimeError (an internal
    error: the planner fixes durations before slots, so this never fires on purpose)."""
    slot_s = (end_ns - start_ns) / NS
    if not abs(profile_s - slot_s) <= 1e-9 * (1.0 + 1e-6 * slot_s):
        raise RuntimeError(f"the {what} has a slot of {slot_s:.9f} s but its motion lasts "
                           f"{profile_s:.9f} s")


# --------------------------------------------------------------------------------------------
# Geometric paths of the feed


@dataclass(frozen=True)
class Line:
    """Straight segment from ``a`` to ``b`` (m)."""

    a: np.ndarray
    b: np.ndarray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @property
    def curvature(self) -> float:
        return 0.0

    def state(self, s, sd, sdd, sddd) -> FeedState:
        d = (self.b - self.a) / max(self.length, 1e-300)
        col = lambda x: np.asarray(x)[:, None]  # noqa: E731
        return FeedState(self.a + col(s) * d, col(sd) * d, col(sdd) * d, col(sddd) * d)


@dataclass(frozen=True)
class GreatCircle:
    """Arc of the focal sphere (radius r about the sphere centre) from ``a`` to ``b``."""

    a: np.ndarray
    b: np.ndarray
    r: float

    @property
    def angle(self) -> float:
        return float(np.arctan2(np.linalg.norm(np.cross(self.a, self.b)), self.a @ self.b))

    @property
    def length(self) -> float:
        return self.r * self.angle

    @property
    def curvature(self) -> float:
        return 1.0 / self.r

    def _basis(self):
        u = self.a / np.linalg.norm(self.a)
        w = self.b - (self.b @ u) * u
        n = np.linalg.norm(w)
        w = w / n if n > 0 else np.zeros(3)
        return u, w

    def state(self, s, sd, sdd, sddd) -> FeedState:
        """p = r (cos(s/r) u + sin(s/r) w); velocity s' e_t, acceleration s'' e_t - s'^2/r e_r,
        jerk (s''' - s'^3/r^2) e_t - 3 s' s''/r e_r."""
        u, w = self._basis()
        phi = np.asarray(s) / self.r
        c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
        er, et = c * u + sn * w, -sn * u + c * w
        sd, sdd, sddd = (np.asarray(x)[:, None] for x in (sd, sdd, sddd))
        return FeedState(self.r * er, sd * et, sdd * et - sd**2 / self.r * er,
                         (sddd - sd**3 / self.r**2) * et - 3 * sd * sdd / self.r * er)


def closest_admissible(p0: np.ndarray, r: float, max_za: float) -> np.ndarray:
    """The point of the focal surface inside the zenith-angle cap closest to ``p0`` (P_h)."""
    n = np.linalg.norm(p0)
    if n < 1e-6:
        raise InfeasibleError("the start position is at the sphere centre, where no closest "
                              "point of the focal surface is defined; start elsewhere")
    s = -p0 / n                                    # pointing of the radial direction
    za = math.atan2(math.hypot(s[0], s[1]), s[2])
    if za > max_za:
        h = math.hypot(s[0], s[1])
        s = np.array([s[0] / h * math.sin(max_za), s[1] / h * math.sin(max_za),
                      math.cos(max_za)])
    return -r * s


# --------------------------------------------------------------------------------------------
# Checking derived mechanisms


@dataclass(frozen=True)
class Peak:
    """How far over (ratio > 1) or under its limits a mechanism gets, and which one."""

    factor: float        # the duration must grow by this factor (>= 0)
    mechanism: str


def _ratio(values: np.ndarray, limit: float) -> float:
    return float(np.max(np.abs(values))) / limit if values.size else 0.0


def ropes(ms, config: Config, stride: int | None = None):
    """Catenary statics of the six ropes at the samples of mechanism states ``ms`` (computed
    with ``masses``) and their rates (:func:`.statics.rope_rates`): ``(CableStatics,
    RopeRates)``. Samples without an equilibrium come back as NaN. ``stride``: the samples are
    consecutive points of a plan (:func:`.statics.catenary_statics`)."""
    rope = statics.Rope(config.cable_linear_density, config.cable_ea)
    towers = config.geometry.towers
    st = statics.catenary_statics(ms.pose.anchor_points, towers, ms.stencil_com[3],
                                  config.cabin_mass, rope, g=config.gravity, strict=False,
                                  stride=stride)
    rates = statics.rope_rates(st, ms.stencil_anchors, towers, ms.stencil_com,
                               config.cabin_mass, rope, config.gravity, STENCIL_S)
    return st, rates


def mechanism_peak(fs: FeedState, config: Config, rule, ms=None) -> tuple[Peak, list]:
    """The stretch factor needed for the derived mechanisms (the limit table's rows the feed's
    pose drives) along the sampled feed states: rates scale as 1/T, accelerations as 1/T^2,
    jerks as 1/T^3. Also returns range problems (which no stretch can fix): ``(mechanism,
    quantity, value, limit)``. ``ms``: the mechanism states of ``fs`` (with the config's
    masses), if already computed."""
    if ms is None:
        ms = mechanism_states(fs.p, fs.v, fs.a, fs.j, config.geometry, rule, config.masses)
    _, rates = ropes(ms, config)
    sampled = limits.values(ms.cabin_omega, ms.pose.cabin_tilt, ms.ab, rates)
    worst: dict[str, float] = {}
    ranges = []
    for row in config.limit_table.derived():
        v = sampled[row.key]
        if row.power == 0:
            peak = float(np.max(np.abs(v)))
            if peak > row.limit:
                ranges.append((row.mechanism, row.quantity, peak, row.limit))
            continue
        # A sample without an equilibrium (NaN) is the tension check's to report, not a
        # stretch.
        ratio = _ratio(np.nan_to_num(v) if row.per_rope else v, row.limit) ** (1 / row.power)
        worst[row.mechanism] = max(worst.get(row.mechanism, 0.0), ratio)
    factor, who = max((f, name) for name, f in worst.items())
    return Peak(factor / MARGIN, who), ranges


def _grid(T: float) -> np.ndarray:
    n = max(50, int(math.ceil(T / CHECK_STEP_S)) + 1)
    return np.linspace(0.0, T, n)


class Stretch:
    """The search for the smallest duration at which a peak meets its limit, to STRETCH_TOL.

    ``step(T, factor)`` takes the factor a peak asks of duration ``T`` (Peak.factor: > 1 too
    short) and returns the next duration to try, or None when the search is done (``best``
    then holds the duration, ``best_at`` what the caller kept for it). Before a duration is
    found that meets the limits, a peak that scaled as its power of 1/T would be met at
    ``T * factor``; one that scales more weakly (a cabin rotation that follows the sky path as
    well as the move) would take many such steps, so the exponent is measured from the last
    two steps (secant in log-log) and the step aimed SECANT_AIM of the way with it, at most
    ``factor`` to the power 1 / MIN_EXPONENT. A step that lands within STRETCH_TOL of the
    limit (by that exponent) ends the search; one that lands past it with more room to
    spare leaves a bracket between the longest failing and the shortest meeting duration,
    which is halved (geometrically) until it is within STRETCH_TOL."""

    def __init__(self):
        self.fail: tuple[float, float] | None = None   # longest failing (T, factor)
        self.best: float | None = None                  # shortest meeting T
        self.best_at = None
        self.exponent = 1.0       # how the factor scales with T, as last measured (<= 1)

    def step(self, T: float, factor: float, keep=None) -> float | None:
        if factor <= 1.0:
            if self.best is None or T < self.best:
                self.best, self.best_at = T, keep
                if factor >= 1.0 - STRETCH_TOL * self.exponent:
                    return None
        else:
            before, self.fail = self.fail, (T, factor)
            if self.best is None:
                return T * self._growth(T, factor, before)
        lo = self.fail[0] if self.fail is not None else None
        if lo is None or self.best <= lo * (1.0 + STRETCH_TOL):
            return None
        return math.sqrt(lo * self.best)

    def _growth(self, T, factor, before) -> float:
        step = max(factor, 1.0005)
        if before is not None:
            T1, f1 = before
            if T > T1 and f1 > factor > 1.0:
                c = max(math.log(f1 / factor) / math.log(T / T1), MIN_EXPONENT)
                if c < 1.0:
                    self.exponent = c
                    step = max(step, math.exp(SECANT_AIM * math.log(factor) / c))
        return step


MIN_EXPONENT = 0.1
SECANT_AIM = 0.8
STRETCH_TOL = 0.005


def _stretch(T0: float, first_limiter: str, evaluate: Callable[[float, np.ndarray], FeedState],
             config: Config, rule, observation: str, what: str, max_s: float = math.inf):
    """Smallest duration >= T0 (within 0.5 %) at which every derived mechanism is within its
    limits; returns (T, limiting mechanism). Refuses durations beyond ``max_s``."""
    T, who, search = T0, first_limiter, Stretch()
    for _ in range(40):
        if T > max_s:
            raise InfeasibleError(
                f"observation {observation!r}: the {what} would need more than {max_s:.0f} s to "
                f"keep the {who} within its limits; relax the {who} limits in the config",
                observation=observation, mechanism=who)
        fs = evaluate(T, _grid(T))
        peak, ranges = mechanism_peak(fs, config, rule)
        if ranges:
            mech, qty, value, limit = ranges[0]
            raise InfeasibleError(
                f"observation {observation!r}: the {what} takes the {mech} {qty} to "
                f"{math.degrees(value):.3f} deg, beyond its range of {math.degrees(limit):g} deg",
                observation=observation, mechanism=mech, quantity=qty, value=value, limit=limit)
        if peak.factor > 1.0:
            who = peak.mechanism
        nxt = search.step(T, peak.factor, who)
        if nxt is None:
            return search.best, search.best_at
        # (a step aimed past the longest allowed tries that first)
        T = max_s if T < max_s < nxt else nxt
    raise InfeasibleError(f"observation {observation!r}: no duration of the {what} keeps the "
                          f"{who} within its limits", observation=observation, mechanism=who)


# --------------------------------------------------------------------------------------------
# Segments


def hold(position: np.ndarray, angle: float, t0_ns: int, t1_ns: int, observation: str) -> Segment:
    """At rest at ``position`` on [t0_ns, t1_ns)."""
    return Segment(kind="hold", observation=observation, start_ns=t0_ns, end_ns=t1_ns,
                   feed=Rest(np.asarray(position, dtype=float)),
                   multibeam=angle_eval(None, angle, t0_ns))


@dataclass(frozen=True)
class Move:
    """A rest-to-rest move along a path: its segment and why it lasts what it lasts."""

    segment: Segment
    duration_s: float
    limited_by: str
    feed_min_s: float


def _path_segment(kind, path, prof: motion.Profile | None, T: float, t0_ns: int, m0: float,
                  m1: float, config: Config, observation: str, info: dict) -> Segment:
    """The segment of a rest-to-rest move along ``path`` with the path profile ``prof`` (None:
    no motion) lasting ``T`` s, the multibeam turned from ``m0`` to ``m1`` in the same time
    (in the config's profile shape)."""
    mb = motion.SHAPES[config.profile_shape].fixed_duration(
        motion.State(m0), motion.State(m1), mechanism_limits(config.multibeam), T,
        axis="multibeam").profile if m1 != m0 else None
    end_ns = t0_ns + ceil_ns(T)
    check_slot(f"{kind} move of {observation!r}", T if prof is None else prof.duration, t0_ns,
               end_ns)
    return Segment(kind=kind, observation=observation, start_ns=t0_ns, end_ns=end_ns,
                   feed=PathMove(path, prof, T, t0_ns), multibeam=angle_eval(mb, m0, t0_ns),
                   info=info)


def _path_profile(geom, feed_lim, T: float, shape: motion.Shape):
    return shape.path_fixed_duration(geom, feed_lim, T, axis="feed").plan.profile \
        if geom.length_m > 0 else None


def move(kind: str, path, t0_ns: int, m0: float, m1: float, config: Config, observation: str,
         rule, budget: vibration.Budget | None = None) -> Move:
    """Plan a rest-to-rest move of the feed along ``path`` (Line or GreatCircle) starting at
    ``t0_ns``, with the multibeam from ``m0`` to ``m1`` (rad) in the same duration. With a
    ``budget`` the path profile is shaped (vibration.choose) until the modelled residual
    meets it. Every profile is of the config's ``profile_shape``."""
    shape = motion.SHAPES[config.profile_shape]
    feed_lim = motion.Limits.of(config.feed_limits["switch"])
    geom = motion.PathGeometry(path.length, path.curvature)
    fastest = shape.path_min_time(geom, feed_lim, axis="feed")
    fmin = fastest.plan.profile.duration
    # Each mechanism's own change under its own limits (Eq. 10): rotation angles, not tilt
    # differences.
    ends = chain.inverse(np.stack([path.a, path.b]), config.geometry,
                         rule.cabin_rotation(np.stack([path.a, path.b])))
    changes = [
        ("cabin", float(rotation_angle(ends.cabin_rotation[:1], ends.cabin_rotation[1:])[0]),
         mechanism_limits(config.cabin)),
        ("A-B rotator axis A", float(abs(ends.theta_a[1] - ends.theta_a[0])),
         mechanism_limits(config.ab_rotator)),
        ("A-B rotator axis B", float(abs(ends.theta_b[1] - ends.theta_b[0])),
         mechanism_limits(config.ab_rotator)),
        ("multibeam", abs(m1 - m0), mechanism_limits(config.multibeam)),
    ]
    T0, who, amount = fmin, "feed", path.length
    for name, change, lim in changes:
        t = shape.min_time(motion.State(0.0), motion.State(change), lim, axis=name) \
            .profile.duration if change > 0 else 0.0
        if t > T0:
            T0, who, amount = t, name, change

    def evaluate(T, u):
        return along(path, _path_profile(geom, feed_lim, T, shape), T, u)

    T, who = _stretch(T0, who, evaluate, config, rule, observation, f"{kind} move")
    prof = _path_profile(geom, feed_lim, T, shape)
    info = {"limited_by": who, "feed_min_s": fmin, "duration_s": T}
    if T == T0:
        info["change"] = amount      # m of path (feed) or rad of turn: what set the duration
    seg = _path_segment(kind, path, prof, T, t0_ns, m0, m1, config, observation, info)
    if budget is None:
        return Move(seg, T, who, fmin)
    # Crossing the back-illumination ramp (or another steep change of the cabin's pose) at
    # speed moves the cabin centre in ways that go with the square of the speed, which
    # shaping cannot remove: when no shaper meets the budget, slower cruises are tried, first
    # only where the path crosses the ramp, then over the whole path.
    windows = ramp_windows(path, config)
    tries = [(1.0, None)] + [(f, windows) for f in SHAPED_SPEEDS[1:] if windows] + \
        [(f, None) for f in SHAPED_SPEEDS[1:]]
    for k, (factor, slow) in enumerate(tries):
        try:
            seg = _shaped_move(kind, path, geom, feed_lim, factor, seg if k == 0 else None,
                               t0_ns, m0, m1, config, observation, rule, budget, slow,
                               stall=k + 1 < len(tries))
            break
        except vibration.NoShaper as exc:
            if k + 1 == len(tries):
                raise budget.infeasible(f"the {kind} of {observation!r}", exc,
                                        observation) from None
    seg = replace(seg, info={**seg.info, "rigid_s": T, "rigid_limited_by": who})
    return Move(seg, seg.info["duration_s"], seg.info["limited_by"], fmin)


SHAPED_SPEEDS = (1.0, 0.7, 0.5, 0.35, 0.25)   # of the switching speed limit (see move)
RAMP_SAMPLES = 2001     # points along a focal path where its zenith angle is looked at


def ramp_windows(path, config: Config) -> list[tuple[float, float]]:
    """The stretches of a focal-surface path (path length, m) whose pointing lies beyond the
    first knot of the back-illumination table, where the feed's axis leans steeply with the
    zenith angle (none for a line or a radial feed)."""
    orient = config.geometry.orientation
    if not isinstance(path, GreatCircle) or orient.name == "radial" or not orient.za \
            or path.length <= 0:
        return []
    u = np.linspace(0.0, path.length, RAMP_SAMPLES)
    z = np.zeros(u.size)
    p = path.state(u, z, z, z).p
    za = np.arctan2(np.hypot(p[:, 0], p[:, 1]), -p[:, 2])
    inside = za >= orient.za[0]
    edges = np.flatnonzero(np.diff(inside.astype(int)))
    bounds = np.concatenate([[0], edges + 1, [u.size]])
    return [(float(u[a]), float(u[min(b, u.size - 1)])) for a, b in zip(bounds[:-1], bounds[1:])
            if inside[a]]


def _chained(pieces: list[motion.Profile]) -> motion.Profile:
    """One profile of consecutive pieces, each starting where the one before ends."""
    t, j, p, v, a = [pieces[0].t], [pieces[0].j], [pieces[0].p], [pieces[0].v], [pieces[0].a]
    T = pieces[0].duration
    for q in pieces[1:]:
        t.append(q.t[1:] + T)
        j.append(q.j)
        p.append(q.p[1:])
        v.append(q.v[1:])
        a.append(q.a[1:])
        T += q.duration
    out = [np.concatenate(x) for x in (t, j, p, v, a)]
    for arr in out:
        arr.setflags(write=False)
    return motion.Profile(t=out[0], j=out[1], p=out[2], v=out[3], a=out[4])


def slow_over(length: float, windows: list[tuple[float, float]], v_fast: float, v_slow: float,
              a_max: float, j_max: float, *, shape: motion.Shape
              ) -> tuple[motion.Profile, float] | None:
    """A rest-to-rest path profile over ``length`` (m) that cruises at ``v_fast`` except
    within ``windows`` (path intervals), which it crosses at ``v_slow`` at most: each speed
    change at the limits in the profile shape ``shape``, the slowing done before a window, the
    speeding up after it. A stretch between windows too short to speed up and slow down again
    is crossed slowly too. Returns the profile and the path length crossed slowly (m); None
    when even the slow profile cannot stop in time."""
    slow = [(max(0.0, lo), min(length, hi)) for lo, hi in windows if hi > lo]
    for _ in range(len(slow) + 2):
        regions, s = [], 0.0
        for lo, hi in slow:
            if lo > s:
                regions.append([s, lo, v_fast])
            regions.append([max(lo, s), hi, v_slow])
            s = max(s, hi)
        if s < length:
            regions.append([s, length, v_fast])
        got = _through(regions, v_fast, a_max, j_max, shape)
        if not isinstance(got, int):
            return got, sum(hi - lo for lo, hi, v in regions if v == v_slow)
        if regions[got][2] == v_slow:
            return None
        slow = sorted(slow + [(regions[got][0], regions[got][1])])
    return None


def _through(regions, v_fast: float, a_max: float, j_max: float, shape: motion.Shape):
    """The profile of :func:`slow_over` through ``regions`` ([start, end, speed]), or the
    index of the first region too short for the change at its end."""
    lim = motion.Limits(v_fast, a_max, j_max)
    pieces, p, v = [], 0.0, 0.0
    for i, (_, end, vr) in enumerate(regions):
        if v < vr:
            up = shape.velocity_min_time(motion.State(p, v), vr, 0.0, lim, axis="feed").profile
            pieces.append(up)
            p, v = up.end.p, vr
        v_next = regions[i + 1][2] if i + 1 < len(regions) else 0.0
        down = shape.velocity_min_time(motion.State(0.0, vr), v_next, 0.0, lim,
                                       axis="feed").profile if v_next < vr else None
        # (a window entered at its speed is left speeding up, wherever that starts)
        cruise = end - p - down.end.p if down is not None else max(0.0, end - p)
        if cruise < 0.0:
            return i
        if cruise > 0.0:
            pieces.append(motion.Profile.from_phases(motion.State(p, vr), [cruise / vr], [0.0]))
            p += cruise
        if down is not None:
            down = replace(down, p=down.p + p)      # the same change, from where it starts
            pieces.append(down)
            p, v = down.end.p, v_next
    return _chained(pieces)


def _scaled(prof: motion.Profile, k: float) -> motion.Profile:
    """The profile run ``k`` times slower (same path; rates / k, accelerations / k^2, ...)."""
    return motion.Profile(t=prof.t * k, j=prof.j / k ** 3, p=prof.p, v=prof.v / k,
                          a=prof.a / k ** 2)


def _shaped_move(kind, path, geom, feed_lim: motion.Limits, factor: float, rigid_seg, t0_ns,
                 m0, m1, config, observation, rule, budget, slow=None,
                 stall: bool = False) -> Segment:
    """The shortest shaped version of a move (vibration.choose) that meets ``budget``, from the
    rigid segment ``rigid_seg`` (None: the rigid move at ``factor`` of the speed limit, at its
    feed's own minimum; with ``slow``, path intervals, at that speed only within them,
    :func:`slow_over`); raises vibration.NoShaper. The shaper convolves the rigid profile of
    the config's ``profile_shape``."""
    shape = motion.SHAPES[config.profile_shape]
    lim = motion.Limits(feed_lim.v_max * factor, feed_lim.a_max, feed_lim.j_max)
    fastest = shape.path_min_time(geom, lim, axis="feed")
    windowed = None
    if slow:
        whole = shape.path_min_time(geom, feed_lim, axis="feed")
        full, sl = whole.scalar_limits, fastest.scalar_limits
        got = slow_over(path.length, slow, full.v_max, sl.v_max, min(full.a_max, sl.a_max),
                        min(full.j_max, sl.j_max), shape=shape)
        if got is None:
            raise vibration.NoShaper("the path's stretches are too short to slow down over")
        windowed, slowed_m = got
    if rigid_seg is None:
        prof = windowed or (fastest.plan.profile if path.length > 0 else None)
        T = prof.duration if prof is not None else 0.0
        # (a windowed profile is longer than the feed's own minimum: no shaping.fastest,
        # which plans rest-to-rest profiles)
        fmin = whole.plan.profile.duration if windowed is not None else T
        info = {"limited_by": "feed", "feed_min_s": fmin, "duration_s": T}
        if factor < 1.0:
            # (what info and the too-little-time message say of a slowed switch)
            info.update(slowed_to=factor,
                        slowed_over_m=slowed_m if windowed is not None else path.length)
        rigid_seg = _path_segment(kind, path, prof, T, t0_ns, m0, m1, config, observation, info)
    info = rigid_seg.info
    T, who = info["duration_s"], info["limited_by"]
    prof = _path_profile(geom, lim, T, shape) if factor == 1.0 and path.length > 0 else \
        windowed or (fastest.plan.profile if path.length > 0 else None)
    rigid = (rigid_seg, vibration.trace(rigid_seg, vibration.instants(T, [prof] if prof else []),
                                        config, rule), prof)

    def make(sprof, Ts, swho, states=False):
        s = _path_segment(kind, path, sprof, Ts, t0_ns, m0, m1, config, observation,
                          {**info, "limited_by": swho, "duration_s": Ts, "rigid_s": T,
                           "rigid_limited_by": who})
        return s, vibration.trace(s, vibration.instants(Ts, [sprof]), config, rule, states)

    def at(Tt, S):
        if windowed is not None:
            return shaping.convolve(_scaled(windowed, (Tt - S.duration) / T), S)
        return shaping.convolve(shape.fixed_duration(
            motion.State(0.0), motion.State(path.length), fastest.scalar_limits,
            Tt - S.duration, axis="feed").profile, S)

    def build(cand):
        if prof is None:
            return None
        S = budget.model.shaper(cand)
        if T == info["feed_min_s"]:
            sprof, base = shaping.fastest(lambda lm: shape.rest_to_rest(path.length, lm), S,
                                          fastest.scalar_limits)
        else:
            sprof, base = shaping.convolve(prof, S), prof

        def admit(s, tr):
            fs = s.feed.at(s.start_ns + np.round(tr.t * NS).astype(np.int64))
            peak, _ = mechanism_peak(fs, config, rule)
            if peak.factor <= 1.0:
                return s, tr
            Ts, swho = _stretch(sprof.duration * peak.factor, peak.mechanism,
                                lambda Tt, u: along(path, at(Tt, S), Tt, u), config, rule,
                                observation, f"shaped {kind} move")
            return make(at(Ts, S), Ts, swho)
        return vibration.Built(sprof, lambda: make(sprof, sprof.duration, "vibration"), base,
                               admit)

    chosen = vibration.choose(budget.model, rigid, build, budget.excess, stall=stall)[0]
    return replace(chosen.segment, trace=chosen.trace)


def limit_words(seg: Segment, config: Config) -> str:
    """What set the duration of a move, in words: the mechanism, and its change and speed
    limit when that alone set it ("the multibeam rotator turning 29.0 deg at up to 0.5
    deg/s")."""
    who, change = seg.info.get("limited_by", "feed"), seg.info.get("change")
    if who == "vibration":
        slowed = seg.info.get("slowed_to")
        also = "" if slowed is None else (
            f", and slowed to {slowed:.0%} of the switching speed over "
            f"{seg.info['slowed_over_m']:.0f} m of its path (the back-illumination ramp)")
        return "shaped so as not to set the cabin swinging on its cables" + also
    if change is None:
        return f"the {who}'s rate, acceleration and jerk limits"
    if who == "feed":
        far = f"{change:.1f} m" if change >= 1.0 else f"{change * 1e3:.1f} mm"
        return (f"the feed moving {far} at up to "
                f"{config.feed_limits['switch'].speed * 1e3:.0f} mm/s")
    lim = {"multibeam": config.multibeam, "cabin": config.cabin}.get(who, config.ab_rotator)
    name = "multibeam rotator" if who == "multibeam" else who
    return (f"the {name} turning {math.degrees(change):.1f} deg at up to "
            f"{math.degrees(lim.limits.speed):.2g} deg/s")


def switch(p0: np.ndarray, p1: np.ndarray, t0_ns: int, m0: float, m1: float, config: Config,
           observation: str, rule, budget: vibration.SwitchBudget | None = None
           ) -> list[Segment]:
    """Source switch from rest at ``p0`` to rest at ``p1`` (Section 3.2): a straight line to
    the admissible focal-surface point closest to ``p0`` (P_h) when ``p0`` is off the surface,
    the focal segment along the sphere to ``p1``'s surface point, and a line off the surface
    when ``p1`` itself is off it (the park position). With a ``budget`` the legs are shaped one
    after the other, each carrying the modelled state of those before it."""
    r, zmax = config.focal_surface_radius, config.max_zenith_angle
    ha = closest_admissible(p0, r, zmax)
    hb = closest_admissible(p1, r, zmax)
    segs: list[Segment] = []
    t = t0_ns
    legs = []
    if np.linalg.norm(p0 - ha) > 1e-9:
        legs.append(("switch_line", Line(p0, ha)))
    if np.linalg.norm(hb - ha) > 1e-9:
        legs.append(("switch_focal", GreatCircle(ha, hb, r)))
    if np.linalg.norm(p1 - hb) > 1e-9:
        legs.append(("switch_line", Line(hb, p1)))
    # The multibeam turns during the focal segment (or the only leg there is).
    turn = next((i for i, (k, _) in enumerate(legs) if k == "switch_focal"), 0)
    angles = [(m0, m1) if i == turn else ((m0, m0) if i < turn else (m1, m1))
              for i in range(len(legs))]
    # The legs after each last at least their length at the switching speed limit.
    least = [path.length / config.feed_limits["switch"].speed for _, path in legs]
    for i, ((kind, path), (a, b)) in enumerate(zip(legs, angles)):
        leg = None if budget is None else budget.leg(i, len(legs), (t - t0_ns) / NS,
                                                     sum(least[i + 1:]))
        mv = move(kind, path, t, a, b, config, observation, rule, leg)
        segs.append(mv.segment)
        if budget is not None:
            budget = budget.after(mv.segment)
        t = mv.segment.end_ns
    return segs


def check_observation(feed, start_ns: int, end_ns: int, config: Config, observation: str,
                      rule) -> None:
    """An observing segment (``feed``: its feed evaluator) cannot be stretched: the feed must
    keep within its observing limits and the derived mechanisms within theirs (rates with
    the search's margin) as they are. Checked every 10 s (the motion of tracks and scans is
    slow and smooth)."""
    n = max(2, int((end_ns - start_ns) / (10 * NS)) + 1)
    t = np.linspace(start_ns, end_ns, n).round().astype(np.int64)
    fs = feed.at(t)
    table = config.limit_table
    for row in table.feed("observe"):
        peak = float(np.max(np.linalg.norm((fs.v, fs.a, fs.j)[row.power - 1], axis=1)))
        if peak > row.limit:
            raise InfeasibleError(
                f"observation {observation!r} itself moves the feed at a {row.quantity} of "
                f"{peak * row.scale:.4g} {row.unit}, beyond the observing limit of "
                f"{row.limit * row.scale:.4g} {row.unit}; scan slower or relax "
                f"{row.source} in the config", observation=observation, mechanism="feed",
                quantity=row.quantity, value=peak, limit=row.limit)
    ms = mechanism_states(fs.p, fs.v, fs.a, fs.j, config.geometry, rule, config.masses)
    _, rates = ropes(ms, config)
    sampled = limits.values(ms.cabin_omega, ms.pose.cabin_tilt, ms.ab, rates)
    for row in table.derived():
        v = sampled[row.key]
        peak = float(np.max(np.abs(np.nan_to_num(v) if row.per_rope else v)))
        is_range = row.power == 0
        if peak > (row.limit if is_range else row.limit * MARGIN):
            bound = (f"beyond its range of {row.limit * row.scale:.4g} {row.unit}" if is_range
                     else f"beyond the limit of {row.limit * row.scale:.4g} {row.unit} (with a "
                     f"{100 * (1 - MARGIN):.1f} % margin)")
            raise InfeasibleError(
                f"observation {observation!r} itself needs a {row.mechanism} {row.quantity} "
                f"of {peak * row.scale:.4g} {row.unit}, {bound}; observe another way or relax "
                f"{row.source} in the config", observation=observation,
                mechanism=row.mechanism, quantity=row.quantity, value=peak, limit=row.limit)


def _warp_limits(P: PathFeed, tau0: float, lim: AxisLimits) -> motion.Limits | None:
    """Limits on the warp tau(t) such that the feed's |a| and |j| stay within ``lim`` while
    tau' <= 1: |a| <= |P''| + |P'| tau'', |j| <= |P'''| + 3 |P''| tau'' + |P'| tau'''."""
    D = P(np.array([tau0]))[:, 0]
    d1, d2, d3 = (float(np.linalg.norm(D[k])) for k in (1, 2, 3))
    if d1 < 1e-12:
        return None
    a_t = 0.999 * (lim.acceleration - 2 * d2) / d1
    j_t = 0.999 * (lim.jerk - 2 * d3 - 6 * d2 * a_t) / d1
    if a_t <= 0 or j_t <= 0 or d1 > lim.speed:
        raise InfeasibleError(f"the observation's own motion ({d1 * 1e3:.3f} mm/s, "
                              f"{d2 * 1e3:.4f} mm/s^2) leaves no room within the feed limits")
    return motion.Limits(1.0, a_t, j_t)


def _edge_zenith(kind: str, P: PathFeed, edge_tau: float, reach_s: float, config: Config,
                 observation: str) -> None:
    """A start (termination) segment runs along the observation's own path for ``reach_s``
    seconds of it before (after) the observation, so it can pass the zenith-angle limit while
    the observation itself stays within it. Say by how much to start later (end earlier)."""
    sign = -1.0 if kind == "start" else 1.0
    lim = config.max_zenith_angle

    def za(u):
        p = P(edge_tau + sign * np.atleast_1d(u))[0]
        return np.arctan2(np.hypot(p[:, 0], p[:, 1]), -p[:, 2])

    u = np.linspace(0.0, reach_s, 65)
    z = za(u)
    if not np.any(z > lim):
        return
    k = int(np.argmax(z > lim))
    a, b = float(u[max(k - 1, 0)]), float(u[k])
    for _ in range(60):                   # the first instant of the path beyond the limit
        m = 0.5 * (a + b)
        a, b = (a, m) if za(m)[0] > lim else (m, b)
    shift_s = max(1, math.ceil(reach_s - a))
    value, limit = beyond(math.degrees(float(z.max())), math.degrees(lim), 4)
    where, advice = (("before", f"start it at least {shift_s} s later") if kind == "start" else
                     ("after", f"end it at least {shift_s} s earlier (start it earlier or "
                      "shorten it)"))
    raise InfeasibleError(
        f"observation {observation!r}: its {kind} segment runs along its path for "
        f"{reach_s:.1f} s {where} it and reaches zenith angle {value} deg, beyond the {limit} "
        f"deg limit; {advice}", observation=observation, mechanism="feed",
        quantity="zenith_angle", value=float(z.max()), limit=lim)


def _warp_segment(kind: str, P: PathFeed, prof: motion.Profile, edge_ns: int, edge_tau: float,
                  m: float, observation: str, info: dict, config: Config) -> Segment:
    T = prof.duration
    dur_ns = ceil_ns(T)
    is_start = kind == "start"
    t0 = edge_ns - dur_ns if is_start else edge_ns
    # How far along its path it runs beyond the edge (a shaped termination's warp starts at
    # -c: the reach is the warp's whole travel).
    _edge_zenith(kind, P, edge_tau, float(prof.end.p - prof.start.p), config, observation)
    check_slot(f"{kind} segment of {observation!r}", T, t0, t0 + dur_ns)
    return Segment(kind=kind, observation=observation, start_ns=t0, end_ns=t0 + dur_ns,
                   feed=TimeWarp(P, prof, edge_ns, edge_tau, is_start),
                   multibeam=angle_eval(None, m, t0), info=info)


def start_termination(kind: str, P: PathFeed, edge_ns: int, edge_tau: float, config: Config,
                      observation: str, m: float, rule,
                      budget: vibration.Budget | None = None) -> Segment | None:
    """Start segment (ending at ``edge_ns``, the observation's start) or termination (starting
    at ``edge_ns``, its end), Section 3.1: the feed moves along the observation's own path P
    (extended beyond the observation) with a time warp tau(t) from rest to tau' = 1 (start) or
    from tau' = 1 to rest (termination), so that position, velocity and acceleration match the
    observation exactly at the edge. ``edge_tau``: the path parameter (s) of the edge. With a
    ``budget`` the warp is shaped: convolution keeps tau' = 1, tau'' = 0 at the observation's
    side, and the edge anchoring keeps its position. The warp is of the config's
    ``profile_shape`` (its boundary accelerations are zero: the paper's shape is defined)."""
    shape = motion.SHAPES[config.profile_shape]
    lim = config.feed_limits[LIMIT_SET[kind]]
    wl = _warp_limits(P, edge_tau, lim)
    if wl is None:
        return None
    is_start = kind == "start"
    s0 = motion.State(0.0, 0.0 if is_start else 1.0, 0.0)
    v1 = 1.0 if is_start else 0.0
    first = shape.velocity_min_time(s0, v1, 0.0, wl, axis="feed")

    def warp(T):
        return shape.velocity_fixed_duration(s0, v1, 0.0, wl, T, axis="feed").profile

    def evaluate(prof_at):
        return lambda T, u: warped(P, tau_samples(prof_at(T), u, edge_tau, is_start))

    T, who = _stretch(first.profile.duration, "feed", evaluate(warp), config, rule, observation,
                      f"{kind} segment", max_s=0.5 * OBS_MARGIN_S)
    prof = warp(T)
    info = {"limited_by": who, "duration_s": T, "feed_min_s": first.profile.duration}
    seg = _warp_segment(kind, P, prof, edge_ns, edge_tau, m, observation, info, config)
    if budget is None:
        return seg

    def make(sprof, swho):
        Ts = sprof.duration
        s = _warp_segment(kind, P, sprof, edge_ns, edge_tau, m, observation,
                          {**info, "limited_by": swho, "duration_s": Ts, "rigid_s": T,
                           "rigid_limited_by": who}, config)
        return s, vibration.trace(s, vibration.instants(Ts, [sprof]), config, rule)

    def build(cand):
        S = budget.model.shaper(cand)
        if T == first.profile.duration:
            sprof, base = shaping.fastest(
                lambda lm: shape.velocity_min_time(s0, v1, 0.0, lm, axis="feed").profile, S, wl)
        else:
            sprof, base = shaping.convolve(prof, S), prof

        def at(Tt):
            return sprof if Tt == sprof.duration else shaping.convolve(warp(Tt - S.duration), S)

        def admit(s, tr):
            fs = s.feed.at(s.start_ns + np.round(tr.t * NS).astype(np.int64))
            peak, _ = mechanism_peak(fs, config, rule)
            if peak.factor <= 1.0:
                return s, tr
            Ts, swho = _stretch(sprof.duration * peak.factor, peak.mechanism, evaluate(at),
                                config, rule, observation, f"shaped {kind} segment",
                                max_s=0.5 * OBS_MARGIN_S)
            return make(at(Ts), swho)
        return vibration.Built(sprof, lambda: make(sprof, "vibration"), base, admit)

    rigid = (seg, vibration.trace(seg, vibration.instants(T, [prof]), config, rule), prof)
    chosen = budget.choose(rigid, build, f"the {kind} segment of {observation!r}")
    out = replace(chosen.segment, trace=chosen.trace)
    return out if "rigid_s" in out.info else replace(out, info={**out.info, "rigid_s": T})


def shift(seg: Segment, dt_ns: int) -> Segment:
    """The same segment ``dt_ns`` later (its evaluators see the original times)."""
    if dt_ns == 0:
        return seg
    return replace(seg, start_ns=seg.start_ns + dt_ns, end_ns=seg.end_ns + dt_ns,
                   feed=shifted(seg.feed, dt_ns), multibeam=shifted(seg.multibeam, dt_ns))
