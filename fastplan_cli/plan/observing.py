"""The segments of one observation, in every mode: its observing pieces (a track, the rows of
a map, the on and off tracks of an on/off, a drift), the transitions or changes between them,
and the start and termination segments at its ends, with the multibeam angle that holds the
requested position angle on the sky.

Takes values (the observation, its start, the resolved options) and returns an
:class:`ObservationPlan`; the planner puts a switch and a hold in front of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..sky import astrometry as astro
from .. import motion
from ..errors import InfeasibleError, MotionError
from ..mechanisms import chain
from ..sky.paths import ChebyshevPath
from ..sky import beams
from ..sky.scans import (SkyLine, alike, astro_target, build_transition, fit_sky, map_rows,
                         nearest_equivalent, offset, place_at, plan_shaped_transition,
                         plan_transition, position_angle_frame, problem_shape, settle_duration,
                         atco13_dirs)
from .evaluators import (AlongLine, AnglePath, AngleWarp, FixedDirection, PathFeed,
                         PlaneMove, Rest, SkyFeed, angle_eval)
from .stages import (MARGIN, OBS_MARGIN_S, Stretch, ceil_ns, check_observation, check_slot,
                     mechanism_limits, mechanism_peak, start_termination)
from . import vibration
from .timeline import LIMIT_SET, AngleState, FeedState, Segment
from ..units import DAY_NS, NS, beyond, utc
from ..input.request import AUTO

TRANSITION_MARGIN_S = 120.0    # rows' sky paths are fitted this far beyond their ends


@dataclass(frozen=True)
class ObservationPlan:
    segments: list            # start ... termination, contiguous
    ready_ns: int             # when the first segment begins (the feed at rest at p1)
    p1: np.ndarray
    m1: float                 # multibeam angle there
    end_ns: int               # when the last segment ends (at rest at p2)
    p2: np.ndarray
    m2: float
    info: dict
    data_ns: int = 0          # when its first observing segment begins
    pre_budget: float | None = None   # what may be left there from before (vibration model)


@dataclass
class _Piece:
    kind: str                  # observe
    label: str | None
    row: int | None
    line: SkyLine | None       # ICRS path of the beam centre (None: drift at a fixed pose)
    start_ns: int
    end_ns: int
    path: ChebyshevPath | None = None
    lo_ns: int = 0
    segment: Segment | None = None


class _Ctx:
    def __init__(self, obs, res, eop, rule, angle):
        self.obs, self.res, self.eop, self.rule = obs, res, eop, rule
        self.cfg = res.config
        self.r = res.config.focal_surface_radius
        self.angle = angle          # multibeam angle the observation starts from
        self.frame = obs.rotation is not None
        self.rotation = obs.rotation    # rad on the sky; "auto" until resolved (_auto_rotation)
        # With a vibration model: what may be left at the first data from before the start
        # segment (set once the start is planned).
        self.pre_budget = None if res.vibration is None else res.vibration.limit

    def fit(self, line: SkyLine, t0: int, t1: int) -> ChebyshevPath:
        return fit_sky(line, t0, t1, self.res.site, self.eop, self.res.atmosphere, self.frame)


def _za_check(ctx: _Ctx, piece: _Piece):
    n = max(2, int((piece.end_ns - piece.start_ns) / (10 * NS)) + 1)
    t = np.linspace(piece.start_ns, piece.end_ns, n).round().astype(np.int64)
    s = piece.path.evaluate(t)[0][:, :3]
    za = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])
    lim = ctx.cfg.max_zenith_angle
    if za.max() > lim:
        k = int(np.argmax(za > lim))
        what = "the target" if piece.row is None and piece.label is None else (
            f"row {piece.row}" if piece.row is not None else f"the {piece.label} position")
        obs = ctx.obs
        whole = "the whole map" if obs.scan is not None else "the on and off positions"
        hint = within_hint(_extent(ctx, obs.start_ns),
                           whole, obs, obs.start_ns, ctx.res, ctx.eop)
        value, limit = beyond(math.degrees(za[k]), math.degrees(lim), 4)
        raise InfeasibleError(
            f"observation {obs.name!r}: {what} reaches zenith angle "
            f"{value} deg at {utc(int(t[k]))}, beyond the "
            f"{limit} deg limit: the observation leaves the workspace partway; "
            f"{hint}", observation=obs.name, mechanism="feed", quantity="zenith_angle",
            value=float(za[k]), limit=lim)


def _extent(ctx: _Ctx, start_ns: int) -> list[astro.Target]:
    """ICRS points whose zenith angles bound the observation's: for a map, the start, middle
    and end of its first, middle and last rows (corners and edge midpoints: the zenith angle
    over a few degrees of sky is largest on its boundary); for an on/off, both positions."""
    obs = ctx.obs
    if obs.scan is not None:
        ra_c, dec_c = place_at(obs.target, start_ns)
        rows = map_rows(ra_c, dec_c, obs.scan, "ra" if obs.mode == "basketweave" else None)
        points = []
        for row in (rows[0], rows[len(rows) // 2], rows[-1]):
            line = row.line(0)
            for f in (0.0, 0.5, 1.0):
                ra, dec = line.radec(np.array([round(f * row.duration_s * NS)]))
                points.append(astro.Target(float(ra[0]), float(dec[0])))
        return points
    pieces, _ = _pieces(ctx, start_ns)
    on, off = pieces[0].line, pieces[1].line
    ra, dec = off.radec(np.array([start_ns]))
    return [astro_target(on.target), astro.Target(float(ra[0]), float(dec[0]))]


def within_hint(points: list, whole: str, obs, start_ns: int, res, eop) -> str:
    """What to do about an observation that leaves the zenith-angle limit: the UTC windows of
    its day in which all of ``points`` (astrometry Targets; ``whole`` names them, a plural
    for several) are within it, and for a map or on/off the starts that fit in them."""
    limit = res.config.max_zenith_angle
    day = start_ns - start_ns % DAY_NS
    windows = None
    for target in points:
        w = astro.windows_within(target, day, day + DAY_NS, res.site, eop, res.atmosphere,
                                 limit)
        windows = w if windows is None else [(max(a, c), min(b, d)) for a, b in windows
                                             for c, d in w if max(a, c) < min(b, d)]
    plural = whole.endswith("s")
    if not windows:
        never = "never come within the limit together" if plural else \
            "never comes within the limit"
        return f"{whole} {never} on {utc(day)[:10]}"
    when = ", ".join(f"{utc(a)[11:19]} to {utc(b)[11:19]}" for a, b in windows)
    hint = (f"that day ({utc(day)[:10]}) {whole} {'are' if plural else 'is'} within the limit "
            f"from {when} UTC")
    length = (obs.end_ns or start_ns) - start_ns
    if len(points) == 1 or length <= 0:
        return hint
    starts = [(a, b - length) for a, b in windows if b - length >= a]
    if not starts:
        return (f"{hint}, shorter than the {length / NS / 60:.1f} min it takes (without its "
                f"transitions): make it smaller")
    fit = ", ".join(f"{utc(a)[11:19]} and {utc(b)[11:19]}" for a, b in starts)
    return (f"{hint}; it takes at least {length / NS / 60:.1f} min (without its transitions), "
            f"so start it between {fit}")


def _observe_segment(ctx: _Ctx, piece: _Piece) -> Segment:
    return Segment(kind="observe", observation=ctx.obs.name, start_ns=piece.start_ns,
                   end_ns=piece.end_ns, feed=SkyFeed(piece.path, ctx.r),
                   multibeam=angle_eval(None, ctx.angle, 0), sky=AlongLine(piece.line),
                   label=piece.label, row=piece.row)


def _state_at(ctx: _Ctx, line_at, t_ns: int) -> FeedState:
    """Feed state at ``t_ns`` of a piece whose sky line starts then (a short local fit)."""
    line = line_at(t_ns)
    path = fit_sky(line, t_ns - 5 * NS, t_ns + 5 * NS, ctx.res.site, ctx.eop,
                   ctx.res.atmosphere, False)
    return SkyFeed(path, ctx.r).at(np.array([t_ns]))


def _multibeam_path(ctx: _Ctx, piece: _Piece, current: float) -> tuple[ChebyshevPath, float]:
    """Fit of the multibeam angle that holds the requested position angle over the piece,
    shifted by whole 60-deg periods to stay in range nearest ``current``."""
    rule, geom = ctx.rule, ctx.cfg.geometry
    state = {}

    def raw(t_ns):
        v = piece.path.evaluate(t_ns)[0]
        p = -ctx.r * v[:, :3]
        pose = chain.inverse(p, geom, rule.cabin_rotation(p))
        north, east = position_angle_frame(piece.path, t_ns)
        m = beams.mechanism_angle(pose.cabin_rotation @ pose.ab_rotation, north, east,
                                  ctx.rotation)
        order = np.argsort(t_ns)
        m_sorted = nearest_equivalent(m[order], state.get("ref", current),
                                      ctx.cfg.multibeam.range)
        out = np.empty_like(m)
        out[order] = m_sorted
        return out[None, :]

    t0, t1 = piece.start_ns, piece.end_ns
    # Choose the branch once, from a coarse sampling, then fit on that branch.
    tc = np.linspace(t0, t1, 9).round().astype(np.int64)
    state["ref"] = current
    first = raw(tc)[0]
    state["ref"] = float(first[0])
    path = ChebyshevPath.fit(raw, t0, t1, piece_s=600.0, degree=16)
    return path, float(path.evaluate(np.array([t1]))[0, 0, 0])


def _even_rotation(ctx: _Ctx, R_feed, north, east, direction: str) -> float:
    """``rotation: auto``: the even rotation for rows along ``direction`` (ra, dec) nearest
    the one the mechanism's current angle gives with the feed frame ``R_feed`` (1, 3, 3) and
    celestial north and east (1, 3) there."""
    current = float(beams.sky_rotation(R_feed, np.array([ctx.angle]), north, east)[0])
    return beams.auto_rotation(ctx.cfg.receiver.offsets,
                               0.0 if direction == "ra" else math.pi / 2, current)


def _map_rotation(ctx: _Ctx, row, t_ns: int) -> float:
    """``rotation: auto`` of a map, at the start of its first row."""
    path = fit_sky(row.line(t_ns), t_ns - 5 * NS, t_ns + 5 * NS, ctx.res.site, ctx.eop,
                   ctx.res.atmosphere, True)
    north, east = position_angle_frame(path, np.array([t_ns]))
    p = -ctx.r * path.evaluate(np.array([t_ns]))[0][:, :3]
    pose = chain.inverse(p, ctx.cfg.geometry,
                         ctx.rule.cabin_rotation(p))
    return _even_rotation(ctx, pose.cabin_rotation @ pose.ab_rotation, north, east,
                          ctx.obs.scan.direction)


def _mb_state(path, t_ns) -> motion.State:
    v = path.evaluate(np.array([t_ns]))[:, 0, 0]
    return motion.State(float(v[0]), float(v[1]), float(v[2]))


def _pieces(ctx: _Ctx, start_ns: int) -> list[_Piece]:
    """The observing pieces without times beyond the first (maps and on/off get theirs as the
    transitions are planned)."""
    obs = ctx.obs
    t = obs.target
    # Maps and off positions are laid out about the target's place at the start (its proper
    # motion during an observation is far below a beam).
    ra_c, dec_c = place_at(t, start_ns)
    if obs.mode in ("otf", "basketweave"):
        dirs = [obs.scan.direction] if obs.mode == "otf" else ["ra", "dec"]
        out = []
        for d in dirs:
            for row in map_rows(ra_c, dec_c, obs.scan, d):
                out.append((row, "ra" if obs.mode == "basketweave" and d == "ra" else
                            ("dec" if obs.mode == "basketweave" else None)))
        return [_Piece("observe", label, row.index, None, 0, 0, lo_ns=0) for row, label in out], \
            [row for row, _ in out]
    if obs.mode == "onoff":
        if obs.off.target is not None:
            off_ra, off_dec = obs.off.target.ra, obs.off.target.dec
        else:
            off_ra, off_dec = offset(ra_c, dec_c, obs.off.ra_offset, obs.off.dec_offset)
        pieces = []
        for _ in range(obs.cycles):
            pieces.append(_Piece("observe", "on", None, SkyLine(t.ra, t.dec, 0, target=t), 0, 0))
            pieces.append(_Piece("observe", "off", None, SkyLine(off_ra, off_dec, 0), 0, 0))
        return pieces, None
    return [_Piece("observe", None, None, SkyLine(t.ra, t.dec, 0, target=t), 0, 0)], None


def _timing(ctx: _Ctx, piece: _Piece, row):
    """A piece's duration (s) and its sky line as a function of its start instant."""
    obs = ctx.obs
    if row is not None:
        return row.duration_s, row.line
    dur_s = obs.on_time_s if piece.label == "on" else (
        obs.off_time_s if piece.label == "off" else obs.duration_s)

    def line_at(ts, base=piece.line):
        return replace(base, t0_ns=ts)
    return dur_s, line_at


def _place(ctx: _Ctx, piece: _Piece, t: int, dur_ns: int, line_at, first: bool, last: bool,
           m_cur: float):
    """Put ``piece`` at [t, t + dur_ns): its fitted sky path, the zenith-angle and mechanism
    checks, its observing segment and (with a rotation) its multibeam path. Returns (segment,
    multibeam path or None, multibeam angle at its end)."""
    obs, res = ctx.obs, ctx.res
    piece.start_ns, piece.end_ns = t, t + dur_ns
    piece.line = line_at(t)
    lo = t - int((OBS_MARGIN_S if first else TRANSITION_MARGIN_S) * NS)
    hi = t + dur_ns + int((OBS_MARGIN_S if last else TRANSITION_MARGIN_S) * NS)
    if obs.mode == "track" and not ctx.frame:
        track = astro.prepare_track(astro_target(obs.target), lo, hi, res.site, ctx.eop,
                                    res.atmosphere)
        piece.path = ChebyshevPath.fit(track.direction, lo, hi)
    else:
        piece.path = ctx.fit(piece.line, lo, hi)
    piece.lo_ns = lo
    if obs.mode == "track":
        check_track_zenith(obs, piece.start_ns, piece.end_ns, res, ctx.eop)
    _za_check(ctx, piece)
    seg = _observe_segment(ctx, piece)
    check_observation(seg.feed, seg.start_ns, seg.end_ns, ctx.cfg, obs.name, ctx.rule)
    if not ctx.frame:
        return seg, None, m_cur
    mp, m_end = _multibeam_path(ctx, piece, m_cur)
    return replace(seg, multibeam=AnglePath(mp)), mp, m_end


SLOT_SLACK_S = 1e-3    # a transition's slot is this much longer than the duration planned
SLOT_ATTEMPTS = 3


@dataclass(frozen=True)
class _Solved:
    """A change as planned, for the next ones of the same problem (:func:`_reused`): its
    problem (scans.problem_shape at its slot's end), slot, split, shaper and gain, the feed
    limits it was planned with, what set its duration and its rigid duration."""

    shape: tuple
    slot_ns: int
    beta: float
    shaper: object
    gain: tuple
    lim: object
    who: str
    rigid_s: float


REUSE_REL = 0.01     # problems this close (scans.alike) take the same solution
REUSED = 2           # how many solved changes are kept: a zigzag's alike step is two back
REUSE_LONGER = (1.0, 1.0005, 1.002)   # the slot of a reused solution, and a little longer


def _sampled(tr, T: float) -> FeedState:
    """A transition's feed states on the grid its limit checks use: every 0.25 s, the two
    axes' phase boundaries and just after them (where one axis has switched its jerk and the
    other not yet, phases of milliseconds, the derived mechanisms take values that a regular
    grid misses and a setpoint on a whole second can hit)."""
    edges = np.concatenate([tr.x.t, tr.y.t])
    u = np.union1d(np.linspace(0.0, T, max(50, int(T / 0.25) + 1)),
                   np.clip(np.concatenate([edges, edges + 1e-6]), 0.0, T))
    return tr.state(u)


def _reused(ctx: _Ctx, solved: list, a: FeedState, target, t_end: int, piece: _Piece,
            dur_ns: int, line_at, last: bool, m_cur: float, mb_prev, kind: str, judge):
    """The change planned with the solution of an earlier one of the same problem (the
    steps of a zigzag map two rows apart, the repeated on/off changes): the same slot, split,
    shaper and gain, if that meets this change's own end state exactly, keeps every
    mechanism within its limits on the limit-check grid and (``judge``) meets this change's
    vibration budget; else None. The solution then keeps the slot that worked. Identical
    problems so get identical durations, and a change costs one build instead of its
    searches."""
    for k, s in enumerate(solved):
        if not alike(problem_shape(a, target(s.slot_ns / NS), ctx.r), s.shape, REUSE_REL,
                     backwards=False):
            continue
        for longer in REUSE_LONGER:
            # (a problem 0.1 % off may need a few ms more than the slot it is alike)
            t = t_end + int(math.ceil(s.slot_ns * longer))
            T = (t - t_end) / NS
            seg, mp, m_end = _place(ctx, piece, t, dur_ns, line_at, False, last, m_cur)
            try:
                built, gain = _rebuilt(ctx, s, a, target, seg.feed.at(np.array([t])), T)
                break
            except (InfeasibleError, MotionError):
                continue
        else:
            continue
        peak, ranges = mechanism_peak(_sampled(built, T), ctx.cfg, ctx.rule)
        # (the output check bounds every peak at the limit itself, stages.MARGIN below it
        # is the searches' own room)
        if ranges or peak.factor * MARGIN > 1.0:
            continue
        mb = None
        if ctx.frame:
            mb = motion.fixed_duration(_mb_state(mb_prev, t_end), _mb_state(mp, t),
                                       mechanism_limits(ctx.cfg.multibeam), T,
                                       axis="multibeam").profile
        change = _transition_segment(ctx, built, t_end, t, kind, mb, m_cur, s.who, piece)
        tinfo = {"duration_s": T, "limited_by": s.who}
        if judge is not None:
            if not judge(change, built):
                continue
            change = replace(change, info={**change.info, "rigid_s": s.rigid_s})
            tinfo["rigid_s"] = s.rigid_s
        # The next alike change starts from the slot that worked (the same from then on).
        solved[k] = replace(s, slot_ns=t - t_end, gain=gain)
        return change, seg, mp, m_end, tinfo
    return None


def _rebuilt(ctx: _Ctx, s: _Solved, a: FeedState, target, end: FeedState, T: float):
    """The change of solution ``s`` built at exactly ``T`` s to ``end``, and its gain. A
    shaped one whose gain does not reach this problem's end state (alike, not identical: the
    deviation's rigid part a few ms short of its minimum) takes the gain found for this
    problem at the same shaper and split, so that alike changes keep the same slot. Raises
    MotionError (or InfeasibleError) if neither can be built."""
    try:
        return build_transition(a, end, s.lim, ctx.r, T, s.beta, s.shaper, s.gain), s.gain
    except MotionError:
        if s.shaper is None:
            raise
    gain = plan_shaped_transition(a, target, s.lim, ctx.r, s.beta, s.shaper, T,
                                  "reused change", True)[3]
    return build_transition(a, end, s.lim, ctx.r, T, s.beta, s.shaper, gain), gain


def _join(ctx: _Ctx, prev: Segment, piece: _Piece, dur_ns: int, line_at, last: bool,
          m_cur: float, mb_prev, recent: list, shape=None, solved: list | None = None,
          judge=None):
    """The transition (or on/off change) from the end of ``prev`` to ``piece``, and the piece
    placed after it. The slot is fixed first, then the transition is built to exactly that
    length towards the piece's own start state; if that cannot be met (the slot's rounding
    or the re-fitted path moved the end state off the reachable set), the duration is settled
    again at the slot and the slot moved, so the profile and its slot always agree.
    ``shape(a, target, tr, T, who, lim, kind, t_end, what)``, with a vibration model, shapes
    the rigid transition (:func:`_shaped_change`), and ``judge(segment, transition)`` says
    whether a change meets its vibration budget. ``solved``: the last changes of this
    observation as planned (:class:`_Solved`, newest first), whose solutions are tried
    first (:func:`_reused`) and which this one joins."""
    obs, cfg, r = ctx.obs, ctx.cfg, ctx.r
    kind = "switch_focal" if obs.mode == "onoff" else "transition"
    change_lim = cfg.feed_limits[LIMIT_SET[kind]]
    t_end = prev.end_ns
    a = prev.feed.at(np.array([t_end]))

    ends: dict[int, FeedState] = {}

    def target(T):          # each instant fitted once: the searches below ask again
        t = t_end + ceil_ns(T)
        if t not in ends:
            ends[t] = _state_at(ctx, line_at, t)
        return ends[t]

    what = (f"transition to row {piece.row}" if piece.row is not None else
            f"change to the {piece.label} position")
    if solved:
        got = _reused(ctx, solved, a, target, t_end, piece, dur_ns, line_at, last, m_cur,
                      mb_prev, kind, judge)
        if got is not None:
            return got
    tr, T = plan_transition(a, target, change_lim, r, what, 5.0, recent)
    recent[:] = [tr] + recent[:1]
    T, tr, who = _stretch_transition(ctx, a, target, change_lim, T, tr, kind)
    rigid_T, shaper, (beta, gain), lim = T, None, (tr.beta, (1.0, 1.0)), change_lim
    if shape is not None:
        T, shaper, who, (beta, gain), lim = shape(a, target, tr, T, who, change_lim, kind,
                                                  t_end, what)
    for _ in range(SLOT_ATTEMPTS):
        # A millisecond of slack keeps the duration reachable once the next piece's path is
        # fitted at its rounded start (checked below, not assumed).
        t = t_end + ceil_ns(T + SLOT_SLACK_S)
        trans_T = (t - t_end) / NS
        seg, mp, m_end = _place(ctx, piece, t, dur_ns, line_at, False, last, m_cur)
        try:
            built = build_transition(a, seg.feed.at(np.array([t])), lim, r, trans_T, beta,
                                     shaper, gain)
        except MotionError:
            if shaper is not None:
                # A shaped deviation planned at its limits (shaping.fastest) may reach just
                # past them at the slot's end state: a slightly longer slot.
                T = trans_T * (1.0 + 1e-3) + SLOT_SLACK_S
                continue
            T = settle_duration(a, target, lim, r, beta, trans_T, what=what)
            T, tr, who = _stretch_transition(ctx, a, target, lim, T, tr, kind)
            beta = tr.beta
            continue
        mb = None
        if ctx.frame:
            mb = motion.fixed_duration(_mb_state(mb_prev, t_end), _mb_state(mp, t),
                                       mechanism_limits(cfg.multibeam), trans_T,
                                       axis="multibeam").profile
        change = _transition_segment(ctx, built, t_end, t, kind, mb, m_cur, who, piece)
        tinfo = {"duration_s": trans_T, "limited_by": who}
        if shape is not None:
            change = replace(change, info={**change.info, "rigid_s": rigid_T})
            tinfo["rigid_s"] = rigid_T
        if solved is not None:
            solved[:] = [_Solved(problem_shape(a, seg.feed.at(np.array([t])), r), t - t_end,
                                 beta, shaper, gain, lim, who, rigid_T)] + solved[:REUSED - 1]
        return change, seg, mp, m_end, tinfo
    raise InfeasibleError(f"observation {obs.name!r}: the {what} could not be fitted to a "
                          f"slot after {SLOT_ATTEMPTS} attempts", observation=obs.name,
                          mechanism="feed", quantity="duration", value=T)


def plan_observation(obs, start_ns: int, res, eop, rule, angle: float) -> ObservationPlan:
    """All segments of one observation (not park) starting its useful data at ``start_ns``."""
    ctx = _Ctx(obs, res, eop, rule, angle)
    if obs.mode == "drift":
        return _plan_drift(ctx, start_ns)
    cfg, r = ctx.cfg, ctx.r
    pieces, rows = _pieces(ctx, start_ns)
    if ctx.rotation == AUTO:
        ctx.rotation = _map_rotation(ctx, rows[0], start_ns)
    segments: list[Segment] = []
    recent: list = []         # the last two transitions, newest first (plan_transition)
    t = start_ns
    mb_paths: list = []
    m_cur = angle
    info = {"transitions": []}
    vib = res.vibration
    start, known = None, None
    shaped_memo: list = []    # the last two shaped changes (_shape_change)
    solved: list = []         # the last changes as planned (_reused)
    for i, piece in enumerate(pieces):
        dur_s, line_at = _timing(ctx, piece, None if rows is None else rows[i])
        dur_ns = round(dur_s * NS)
        last = i == len(pieces) - 1
        if i == 0:
            seg, mp, m_end = _place(ctx, piece, t, dur_ns, line_at, True, last, m_cur)
        else:
            shape = judge = None
            if vib is not None:
                def shape(a, target, tr, T, who, lim, kind, t_end, what, known=known, i=i,
                          dur_s=dur_s, piece=piece):
                    return _shaped_change(ctx, known, a, target, tr, T, who, lim, kind, t_end,
                                          piece, start_ns, what, dur_s, len(pieces) - 1 - i,
                                          shaped_memo, recent)

                def judge(change, built, known=known, i=i, dur_s=dur_s):
                    excess = _change_excess(ctx, known, (change.start_ns - start_ns) / NS,
                                            dur_s, len(pieces) - 1 - i)
                    T = change.duration_s
                    tr_ = vibration.trace(change, vibration.instants(T, [built.x, built.y]),
                                          cfg, rule)
                    return excess(T, vibration.contribution(tr_, vib)) <= 1.0
            change, seg, mp, m_end, tinfo = _join(ctx, segments[-1], piece, dur_ns, line_at,
                                                  last, m_cur,
                                                  mb_paths[-1] if mb_paths else None, recent,
                                                  shape, solved, judge)
            segments.append(change)
            info["transitions"].append({"after": i - 1, **tinfo})
            if vib is not None:
                known = known.through(change, cfg, rule)
        if mp is not None:
            mb_paths.append(mp)
        if i == 0 and vib is not None:
            # The start first: the transitions' budgets carry its oscillation.
            start, m1 = _start(ctx, piece, mb_paths, angle, _shares(pieces)[1])
            known = vibration.Known.at(vib)
            if start is not None:
                known = known.through(start, cfg, rule)
            ctx.pre_budget = vib.limit * (_shares(pieces)[0] if start is not None else 1.0)
        m_cur = m_end
        if vib is not None:
            known = known.through(seg, cfg, rule)
            seg = replace(seg, trace=known.last)
        segments.append(seg)
        t = piece.end_ns
    # Start and termination along the first and last pieces' own paths.
    first, last = pieces[0], pieces[-1]
    if vib is None:
        start, m1 = _start(ctx, first, mb_paths, angle, 0.0)
    P1 = PathFeed(last.path, r)
    term = start_termination("termination", P1, last.end_ns, (last.end_ns - last.lo_ns) / NS,
                             cfg, obs.name, m_cur, rule, _own(vib, vibration.END_SHARE))
    m2 = m_cur
    if ctx.frame and term is not None:
        term, m2 = _ramp_multibeam(ctx, term, mb_paths[-1], last.end_ns, False)
    if start is not None:
        segments.insert(0, start)
    if term is not None:
        segments.append(term)
    ready = segments[0].start_ns
    p1 = np.asarray(segments[0].feed.at(np.array([ready])).p[0])
    end = segments[-1].end_ns
    p2 = np.asarray(segments[-1].feed.at(np.array([end])).p[0])
    pre = None if vib is None else ctx.pre_budget
    return ObservationPlan(segments, ready, p1, float(m1), end, p2, float(m2), info,
                           first.start_ns, pre)


def _own(vib, share: float):
    return None if vib is None else vibration.own_budget(vib, share)


def _shares(pieces) -> tuple[float, float]:
    """Of the vibration limit at an observation's first data: what may come from before its
    start segment, and what the start segment itself may leave (plan/vibration.py)."""
    if len(pieces) > 1:
        return vibration.PIECES_PRE_SHARE, vibration.PIECES_START_SHARE
    return vibration.PRE_SHARE, 1.0 - vibration.PRE_SHARE


def _start(ctx: _Ctx, first: _Piece, mb_paths: list, angle: float, share: float):
    """The start segment along the first piece's own path (Section 3.1) or None, its
    multibeam ramped to the piece's angle, and the angle it starts from at rest; with a
    vibration model its own oscillation at most ``share`` of the limit."""
    start = start_termination("start", PathFeed(first.path, ctx.r), first.start_ns,
                              (first.start_ns - first.lo_ns) / NS, ctx.cfg, ctx.obs.name, angle,
                              ctx.rule, _own(ctx.res.vibration, share))
    if start is not None and ctx.frame:
        return _ramp_multibeam(ctx, start, mb_paths[0], first.start_ns, True)
    return start, angle


CHANGE_GENTLER = (1.0, 0.6, 0.35)   # of a change's acceleration and jerk limits (see below)


def _shaped_change(ctx: _Ctx, known, a, target, tr, T: float, who: str, lim, kind: str,
                   t_end: int, piece: _Piece, data_ns: int, what: str, piece_s: float,
                   later: int, memo: list, recent: list):
    """:func:`_shape_change`, and where no shaper meets the budget (the cabin's pose changing
    steeply under the move, as across the back-illumination ramp, shakes the cabin in ways
    that go with the square of the speed and that shaping cannot remove) the same for the
    change planned again with gentler acceleration and jerk limits. Returns its results and
    the limits used."""
    from ..input.config import AxisLimits
    for k, f in enumerate(CHANGE_GENTLER):
        use = lim if f == 1.0 else AxisLimits(lim.speed, lim.acceleration * f, lim.jerk * f)
        if f != 1.0:
            tr, T = plan_transition(a, target, use, ctx.r, what, T, recent)
            T, tr, who = _stretch_transition(ctx, a, target, use, T, tr, kind)
        try:
            return _shape_change(ctx, known, a, target, tr, T, who, use, kind, t_end, piece,
                                 data_ns, what, piece_s, later, memo,
                                 stall=k + 1 < len(CHANGE_GENTLER)) + (use,)
        except vibration.NoShaper as exc:
            if k + 1 == len(CHANGE_GENTLER):
                raise vibration.Budget(ctx.res.vibration, None).infeasible(
                    f"the {what} of {ctx.obs.name!r}", exc, ctx.obs.name) from None


# How a map's later changes are predicted to repeat a change's own state: as it is (a
# raster's fly-backs, every other step of a zigzag) and with alternating sign (an on/off's
# way back, a zigzag's step back: measured 0.45 and 0.54 of the state off these).
LATER_SIGNS = (1.0, -1.0)


def _change_excess(ctx: _Ctx, known, since_s: float, piece_s: float, later: int):
    """The budget of a change starting ``since_s`` after the observation's first data
    (:func:`_shape_change`): ``excess(duration_s, z)``, <= 1 within it.

    The limit holds at the next piece's start: the observation's known state decayed over the
    change plus its own ``z`` (both exact in the model), plus what came before the start
    segment by its decayed bound (its phase is unknown; the residual is a norm). Room is left
    for the ``later`` changes, predicted from ``z`` in its known phase: each later piece's
    start, one piece and this change's duration after the last, is within the limit with
    every later change adding ``z`` again, and again with alternating sign (LATER_SIGNS).
    The prediction only shares the room out; each later change is judged on its own state."""
    vib = ctx.res.vibration

    def ratio(state, t_s):
        allowed = vib.limit - ctx.pre_budget * vib.decay_factor(t_s)
        return vibration.worst_ratio(vib.residual(state), allowed)

    def excess(Tt, z):
        Tt = np.asarray(Tt, dtype=float)
        P = piece_s + Tt
        at_next = vib.decay(known.z, Tt) + z
        worst = ratio(at_next, since_s + Tt)
        for sign in LATER_SIGNS:
            state = at_next
            for k in range(1, later + 1):
                state = vib.decay(state, P) + sign ** k * z
                worst = np.maximum(worst, ratio(state, since_s + Tt + k * P))
        return worst
    return excess


def _shape_change(ctx: _Ctx, known, a, target, tr, T: float, who: str, lim, kind: str,
                  t_end: int, piece: _Piece, data_ns: int, what: str, piece_s: float,
                  later: int, memo: list, stall: bool = False):
    """The shortest shaping of a transition (or on/off change) that keeps the observation's
    known modelled state plus the decayed bound of what came before its start segment within
    the limit at the next piece's start (plan/vibration.py), and leaves room for the ``later``
    changes after it, pieces of ``piece_s`` s apart, predicted to repeat its own state in its
    known phase (:func:`_change_excess`; without that a map of short rows runs out of room).
    ``memo``: the last two shaped changes of this observation, (problem shape, candidate,
    split, gain), newest first; one alike this change's rigid problem (scans.alike: a map's
    rows are) has its candidate tried first, at its split and gain. ``stall``: the search may
    give up early (vibration.choose; a gentler change is tried next). Returns (duration, shaper
    or None, what set the duration, (budget split, gain on the deviation's limits))."""
    vib = ctx.res.vibration
    excess = _change_excess(ctx, known, (t_end - data_ns) / NS, piece_s, later)

    def segment(tr_, T_):
        return _transition_segment(ctx, tr_, t_end, t_end + ceil_ns(T_), kind, None, ctx.angle,
                                   who, piece)

    def traced(seg, tr_, T_):
        return vibration.trace(seg, vibration.instants(T_, [tr_.x, tr_.y]), ctx.cfg, ctx.rule)

    splits, limited = {}, {}     # per candidate: (split, gain); what its stretch was set by
    like = next((m for m in memo if tr.shape is not None and alike(tr.shape, m[0])), None)

    def build(cand):
        # Each shaper searches its own split (a shared one made a candidate's duration depend
        # on which were tried before it, and so on its budget).
        S = vib.shaper(cand)
        reuse = like is not None and cand == like[1]
        try:
            tr_s, T_s, beta, gain = plan_shaped_transition(
                a, target, lim, ctx.r, like[2] if reuse else tr.beta, S, T + S.duration,
                what, reuse, like[3] if reuse else None)
        except (InfeasibleError, MotionError):
            return None
        splits[cand] = (beta, gain)

        def finish():
            seg = segment(tr_s, T_s)
            return seg, traced(seg, tr_s, T_s)

        def admit(seg, t_):
            fs = seg.feed.at(seg.start_ns + np.round(t_.t * NS).astype(np.int64))
            peak = mechanism_peak(fs, ctx.cfg, ctx.rule)[0]
            if peak.factor <= 1.0:
                return seg, t_
            # (shaping.fastest raised the deviation's limits, not the derived mechanisms')
            got = _stretch_shaped(ctx, a, target, lim, T_s * peak.factor, splits[cand][0], S,
                                  gain, peak.mechanism, kind)
            if got is None:
                return None
            tr_l, T_l, limited[cand] = got
            seg = segment(tr_l, T_l)
            return seg, traced(seg, tr_l, T_l)
        return vibration.Built(None, finish, None, admit)

    rigid = segment(tr, T)
    chosen = vibration.choose(vib, (rigid, traced(rigid, tr, T), None), build, excess,
                              like[1] if like is not None else None, stall,
                              tailor=ctx.obs.mode == "onoff")[0]
    if chosen.candidate.n == 0:
        return T, None, who, (tr.beta, (1.0, 1.0))
    if tr.shape is not None:
        memo[:] = [(tr.shape, chosen.candidate) + splits[chosen.candidate]] + memo[:1]
    return (chosen.segment.duration_s, vib.shaper(chosen.candidate),
            limited.get(chosen.candidate, "vibration"), splits[chosen.candidate])


def _stretch_shaped(ctx: _Ctx, a, target, lim, T0: float, beta: float, shaper, gain,
                    who: str, kind: str):
    """A shaped transition stretched until the derived mechanisms fit: the same shaper, split
    and gain at the shortest fixed duration from ``T0`` on (the target moving meanwhile), as
    :func:`_stretch_transition` does for a rigid one. Returns (transition, duration, what set
    it), or None if no duration can be built or fits."""
    def rebuild(T):
        return T, build_transition(a, target(T), lim, ctx.r, T, beta, shaper, gain)
    try:
        T, tr, who = _stretched(ctx, *rebuild(T0), who, rebuild, kind)
    except InfeasibleError:         # (MotionError too: a duration the deviation cannot meet)
        return None
    return tr, T, who


def _ramp_multibeam(ctx, seg: Segment, path, edge_ns: int, is_start: bool):
    """The multibeam during a start (termination) segment: from rest to the observation's own
    angle, rate and acceleration at its edge (and back to rest), position free."""
    st = _mb_state(path, edge_ns)
    T = seg.duration_s
    lim = mechanism_limits(ctx.cfg.multibeam)
    if is_start:
        prof = motion.velocity_fixed_duration(motion.State(0.0), st.v, st.a, lim, T,
                                              axis="multibeam").profile
        shift = st.p - prof.end.p
    else:
        prof = motion.velocity_fixed_duration(motion.State(0.0, st.v, st.a), 0.0, 0.0, lim, T,
                                              axis="multibeam").profile
        shift = st.p

    rest = float(shift + (prof.p[0] if is_start else prof.end.p))
    if np.abs(rest) > ctx.cfg.multibeam.range:
        raise InfeasibleError(f"observation {ctx.obs.name!r}: the multibeam would leave its range "
                              "while ramping", observation=ctx.obs.name, mechanism="multibeam")
    return replace(seg, multibeam=AngleWarp(prof, edge_ns, T, is_start, shift),
                   info=_general(ctx, seg.info, "multibeam")), rest


def _general(ctx, info: dict, what: str) -> dict:
    """``info`` marked, when the config asks for the paper's profile shape, with what of the
    segment was planned with the general solver instead (``what``: feed, multibeam): a
    transition, an on/off change and a multibeam ramp join states that move with the sky, whose
    accelerations are not zero, and the paper's shape is defined for zero ones only."""
    return {**info, "general_solver": what} if ctx.cfg.profile_shape == "paper" else info


def _transition_segment(ctx, tr, t0: int, t1: int, kind: str, mb, m_cur, who, piece):
    T = tr.duration_s
    check_slot(f"{kind} of {ctx.obs.name!r}", T, t0, t1)
    if mb is not None:
        check_slot(f"{kind} of {ctx.obs.name!r} (multibeam)", mb.duration, t0, t1)
    mbe = angle_eval(mb, m_cur, t0) if mb is not None else angle_eval(None, ctx.angle, t0)
    return Segment(kind=kind, observation=ctx.obs.name, start_ns=t0, end_ns=t1,
                   feed=PlaneMove(tr, t0),
                   multibeam=mbe, row=piece.row, label=None,
                   info=_general(ctx, {"limited_by": who, "duration_s": T},
                                 "feed" if mb is None else "feed and multibeam"))


def _stalled(factor: float, previous: float | None) -> bool:
    """A peak within its limit but inside the search's margin (``stages.MARGIN``) that the last
    stretch hardly lowered (by under a tenth of what it asked) is not the transition's: it is
    the state of the path it leaves or joins (e.g. the cabin's angular acceleration along a
    scan row), which no duration changes and the output check bounds at the limit itself."""
    return (previous is not None and factor * MARGIN <= 1.0
            and previous - factor < 0.1 * (previous - 1.0))


def _stretch_transition(ctx, a, target, lim, T, tr, kind):
    """Stretch a transition until the derived mechanisms fit (the target moves meanwhile)."""
    def rebuild(T_):
        T_ = settle_duration(a, target, lim, ctx.r, tr.beta, T_, what=kind)
        return T_, build_transition(a, target(T_), lim, ctx.r, T_, tr.beta)
    return _stretched(ctx, T, tr, "feed", rebuild, kind)


def _stretched(ctx, T, tr, who: str, rebuild, kind: str):
    """The stretch search (stages.Stretch) from transition ``tr`` of ``T`` s, ``rebuild(T)``
    giving the (duration, transition) planned for a duration asked: (T, transition, what set
    it). Raises InfeasibleError for a range no stretch can fix, or if no duration fits."""
    prev, search = None, Stretch()
    for _ in range(30):
        peak, ranges = mechanism_peak(_sampled(tr, T), ctx.cfg, ctx.rule)
        if ranges:
            mech, qty, value, limit = ranges[0]
            raise InfeasibleError(
                f"observation {ctx.obs.name!r}: a {kind} takes the {mech} {qty} to "
                f"{math.degrees(value):.3f} deg, beyond its range of {math.degrees(limit):g} deg",
                observation=ctx.obs.name, mechanism=mech, quantity=qty, value=value,
                limit=limit)
        if search.best is None and _stalled(peak.factor, prev):
            return T, tr, who
        if peak.factor > 1.0:
            who, prev = peak.mechanism, peak.factor
        nxt = search.step(T, peak.factor, (T, tr, who))
        if nxt is None:
            return search.best_at
        T, tr = rebuild(nxt)
    raise InfeasibleError(f"observation {ctx.obs.name!r}: no {kind} duration keeps the {who} "
                          "within its limits", observation=ctx.obs.name, mechanism=who)


def check_track_zenith(obs, start_ns: int, end_ns: int, res, eop) -> None:
    """A tracked target beyond the zenith-angle limit at any time of its observation is
    infeasible; say when that day it is within the limit."""
    limit = res.config.max_zenith_angle
    target = astro_target(obs.target)
    n = max(2, int((end_ns - start_ns) / (10 * NS)) + 1)
    t = np.linspace(start_ns, end_ns, n).round().astype(np.int64)
    _, zd = astro.observed(target, t, res.site, eop, res.atmosphere)
    if zd.max() <= limit:
        return
    k = int(np.argmax(zd > limit))
    hint = within_hint([target], "it", obs, start_ns, res, eop)
    value, limit_text = beyond(math.degrees(zd[k]), math.degrees(limit), 4)
    raise InfeasibleError(
        f"observation {obs.name!r}: the target is at zenith angle "
        f"{value} deg at {utc(int(t[k]))}, beyond the {limit_text} deg limit; {hint}",
        observation=obs.name, mechanism="feed", quantity="zenith_angle",
        value=float(zd[k]), limit=limit)


def _plan_drift(ctx: _Ctx, start_ns: int) -> ObservationPlan:
    """A drift: the feed holds still where the target will be at mid-drift (or at the given
    az, za) while the sky drifts through; no start or termination is needed."""
    obs, res, cfg = ctx.obs, ctx.res, ctx.cfg
    dur_ns = round(obs.duration_s * NS)
    mid = start_ns + dur_ns // 2
    if obs.position is not None:
        s = np.asarray(astro.direction(*obs.position), dtype=float).reshape(3)
    else:
        s = atco13_dirs(obs.target.ra, obs.target.dec, np.array([mid]), res.site, ctx.eop,
                         res.atmosphere, obs.target)[0]
    za = math.atan2(math.hypot(s[0], s[1]), s[2])
    if za > cfg.max_zenith_angle:
        value, limit = beyond(math.degrees(za), math.degrees(cfg.max_zenith_angle), 4)
        raise InfeasibleError(f"observation {obs.name!r}: the drift position is at zenith angle "
                              f"{value} deg, beyond the {limit} deg limit",
                              observation=obs.name, mechanism="feed", quantity="zenith_angle",
                              value=za, limit=cfg.max_zenith_angle)
    p = -ctx.r * s
    az, zd = astro.az_zd(s)
    site, eop, atm = res.site, ctx.eop, res.atmosphere
    m = ctx.angle
    if obs.rotation is not None:
        ra, dec = astro.observed_to_icrs(az, zd, np.array([mid]), site, eop, atm)
        ra, dec = float(np.ravel(ra)[0]), float(np.ravel(dec)[0])
        line = SkyLine(ra, dec, mid)
        path = fit_sky(line, mid - 5 * NS, mid + 5 * NS, site, eop, atm, True)
        north, east = position_angle_frame(path, np.array([mid]))
        pose = chain.inverse(p[None], cfg.geometry,
                             ctx.rule.cabin_rotation(p[None]))
        R_feed = pose.cabin_rotation @ pose.ab_rotation
        if ctx.rotation == AUTO:
            ctx.rotation = _even_rotation(ctx, R_feed, north, east, "ra")
        raw = beams.mechanism_angle(R_feed, north, east, ctx.rotation)
        m = float(nearest_equivalent(raw, ctx.angle, cfg.multibeam.range)[0])

    seg = Segment(kind="observe", observation=obs.name, start_ns=start_ns,
                  end_ns=start_ns + dur_ns, feed=Rest(p),
                  multibeam=angle_eval(None, m, start_ns),
                  sky=FixedDirection(az, zd, site, eop, atm))
    check_observation(seg.feed, seg.start_ns, seg.end_ns, cfg, obs.name, ctx.rule)
    pre = None if res.vibration is None else res.vibration.limit
    return ObservationPlan([seg], start_ns, p, m, seg.end_ns, p, m, {}, start_ns, pre)
