"""From a parsed request and a configuration to a :class:`~fastplan_cli.plan.timeline.Plan`, and
from a plan to the setpoints of every mechanism at the sample instants.

Options are resolved once, at the top, with the precedence command-line flags > request fields
> config file > built-in defaults.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import motion
from ..sky import astrometry as astro
from ..sky.beams import BeamSky
from ..input import iers
from ..input.config import Config, load_config
from ..errors import InfeasibleError, Problem, RequestError
from ..mechanisms import statics
from ..mechanisms.chain import feed_axis
from ..mechanisms.states import mechanism_states
from ..mechanisms.rotations import tilt_torsion_angles
from ..input.request import Observation, Request
from .observing import check_track_zenith, plan_observation
from .stages import hold, ropes, shift, switch
from . import vibration
from .timeline import Plan, Segment
from ..units import NS, utc
from .._arrays import unique

CHUNK_SAMPLES = 10_000
LIMIT_SLACK = 1e-9       # relative slack of limit checks on sampled output (float rounding)


@dataclass(frozen=True)
class Options:
    """Command-line overrides (``None``: not given)."""

    config: str | None = None
    rate_hz: float | None = None
    iers: Path | None = None


@dataclass(frozen=True)
class Resolved:
    """What a request plans with, resolved once (:func:`resolve`): the config, the rate, the
    atmosphere, the Earth-orientation source, the site, the pose rule and the vibration
    model."""

    config: Config
    period_ns: int
    rate_hz: float
    atmosphere: astro.Atmosphere | None
    eop_table: iers.IersTable | iers.RowsOnDemand | None
    eop_source: str
    site: astro.Site
    rule: object            # pose distribution: has cabin_rotation(p)
    vibration: vibration.Model | None = None   # None: a rigid cabin
    eop_named: str | None = None   # the --iers table named explicitly: it must cover the plan


def _option_period_ns(rate_hz: float) -> int:
    """The sample period (ns) of ``--rate-hz``: within the rates a request may ask for, and a
    whole number of ns as :func:`~fastplan_cli.units.period_ns` checks a request's."""
    from ..input.config import RATE_HZ
    from ..units import UnitError, parse_quantity, period_ns
    lo, hi = RATE_HZ
    if not lo <= rate_hz <= hi:       # also NaN and infinities
        raise RequestError([Problem("--rate-hz", 0, 0, "", f"{rate_hz:g} Hz is outside "
                                    f"{lo:g} to {hi:g} Hz; use e.g. 10, 8 or 2")])
    try:     # the shortest decimal that reads back as the float: what was typed
        return period_ns(parse_quantity(f"{rate_hz!r} Hz", "frequency"))
    except UnitError as exc:
        raise RequestError([Problem("--rate-hz", 0, 0, "", str(exc))]) from None


def resolve(request: Request, options: Options) -> Resolved:
    """Config, rate, atmosphere and the Earth-orientation source, by precedence."""
    base = Path(request.file).parent
    if options.config is not None:
        config = load_config(options.config, Path.cwd())
    else:
        try:
            config = load_config(request.config, base)
        except RequestError as exc:
            w = request.config_where
            if w is None:
                raise
            # A config that cannot be read is the request's `config:` line's problem; one
            # found inside the config keeps its own file, line, column and field.
            raise RequestError([p if p.line or p.field else w.problem(p.message)
                                for p in exc.problems]) from None
    if options.rate_hz is not None:
        period_ns = _option_period_ns(options.rate_hz)
    elif request.period_ns is not None:
        period_ns = request.period_ns
    else:
        period_ns = config.period_ns
    if request.atmosphere == "none":
        atmosphere = None
    else:
        a = request.atmosphere if request.atmosphere is not None else config.atmosphere
        atmosphere = astro.Atmosphere(a.pressure_hpa, a.temperature_c, a.humidity,
                                      config.wavelength)
    table, source = None, ""
    if request.dut1_s is not None and request.polar_motion is not None:
        source = "request"
    else:
        named = options.iers if options.iers is not None else config.iers_table
        if named is not None:
            try:
                table = iers.load_finals2000a(named)
            except OSError as exc:
                raise RequestError([Problem(str(named), 0, 0, "", f"cannot read IERS "
                                            f"table: {exc.strerror}")]) from None
        else:
            table = iers.bundled_astropy_rows()     # parsed around the days asked for
            if table is not None:
                # Name the package version, not its install path, so plans do not depend on
                # where the environment lives (its __version__: importlib.metadata would add
                # 12 ms to every start).
                import astropy_iers_data
                table = replace(table, source="astropy-iers-data "
                                f"{astropy_iers_data.__version__} finals2000A.all")
        source = table.source if table is not None else \
            "none: UT1-UTC and polar motion taken as 0 (WARNING: give dut1 and polar_motion " \
            "or an IERS table with --iers; |UT1-UTC| reaches 0.9 s, 13 arcsec of hour angle)"
    site = astro.Site(config.longitude, config.latitude, config.height)
    from ..input.config import pose_rule
    return Resolved(config, period_ns, NS / period_ns, atmosphere, table, source, site,
                    pose_rule(config), _vibration(request, config),
                    str(options.iers) if options.iers is not None and source != "request"
                    else None)


def _vibration(request: Request, config: Config) -> vibration.Model | None:
    """The suspension model: the config's ``vibration`` section, which the request's may turn
    off or override key by key."""
    given, base = request.vibration, config.vibration
    if given == "off" or (given is None and base is None):
        return None
    if given is None:
        given = {}
    band = ((given["band"][0].si, given["band"][1].si) if "band" in given else
            (base.band_hz if base else None))
    zeta = float(given["damping_ratio"]) if "damping_ratio" in given else \
        (base.damping_ratio if base else None)
    limit = given["max_residual"].si if "max_residual" in given else \
        (base.max_residual if base else None)
    missing = [k for k, v in (("band", band), ("damping_ratio", zeta), ("max_residual", limit))
               if v is None]
    if missing:
        raise RequestError([given["_where"].problem(
            f"the config has vibration: off, so the request must give {', '.join(missing)} "
            "too, e.g. {band: [0.12 Hz, 0.2 Hz], damping_ratio: 0.004, max_residual: 1 mm}")])
    return vibration.Model.build(band[0], band[1], zeta, limit)


def earth_orientation(request: Request, res: Resolved, t_ns: int) -> astro.EarthOrientation:
    """UT1-UTC and polar motion at ``t_ns``: request values first, then the table, else 0."""
    dut1, pm = request.dut1_s, request.polar_motion
    tab, fallback = None, res.eop_source
    if (dut1 is None or pm is None) and res.eop_table is not None:
        try:
            tab = res.eop_table.orientation_at(t_ns)
        except iers.EopRangeError as exc:
            if res.eop_named is not None:
                # A table named on the command line is meant to be used: refuse, not fall back.
                raise RequestError([Problem(res.eop_named, 0, 0, "", f"--iers: {exc}")]) \
                    from None
            fallback = (f"WARNING: {exc}; UT1-UTC and polar motion taken as 0 (|UT1-UTC| reaches "
                        "0.9 s, 13 arcsec of hour angle)")
    d = dut1 if dut1 is not None else (tab.dut1_s if tab else 0.0)
    xp, yp = pm if pm is not None else ((tab.xp_rad, tab.yp_rad) if tab else (0.0, 0.0))
    src = "request" if dut1 is not None and pm is not None else \
        (tab.source if tab else fallback)
    return astro.EarthOrientation(d, xp, yp, src)


def _initial_position(request: Request, cfg: Config, end_state=None):
    sf = request.start_from
    if sf.kind == "park":
        return cfg.park.copy(), 0.0, None
    if sf.kind == "xyz":
        p = np.array(sf.xyz, dtype=float)
        if np.linalg.norm(p) < 1.0:
            raise RequestError([sf.where.problem("the start position is within 1 m of the sphere "
                                                 "centre, where the feed axis is undefined; "
                                                 "give a point near the focal surface")])
        check_workspace(p, cfg, sf.where)
        za = math.atan2(math.hypot(p[0], p[1]), -p[2])
        if za > cfg.max_zenith_angle:
            # (every leg of a switch from there would run beyond the limit, which the output
            # check refuses: say so here, with the position)
            raise RequestError([sf.where.problem(
                f"the start position points at zenith angle {math.degrees(za):.3f} deg, beyond "
                f"the zenith-angle limit of {math.degrees(cfg.max_zenith_angle):g} deg, and the "
                "planner moves the feed within the limit only; give a position within it "
                "(or park)")])
        return p, 0.0, None
    if sf.kind == "azza":
        if sf.za > cfg.max_zenith_angle:
            raise RequestError([sf.where.problem(
                f"za {math.degrees(sf.za):.3f} deg is beyond the zenith-angle limit of "
                f"{math.degrees(cfg.max_zenith_angle):g} deg")])
        s = astro.direction(sf.az, sf.za)
        return -cfg.focal_surface_radius * np.asarray(s, dtype=float).reshape(3), 0.0, None
    path = Path(sf.plan)
    if end_state is not None:
        path = Path(end_state)
    elif not path.is_absolute():
        path = Path(request.file).parent / path
    p, angle, t_end = load_end_state(path, sf.where)
    check_workspace(p, cfg, sf.where, f"the earlier plan {str(path)!r} ends at")
    return p, angle, t_end


def check_workspace(p: np.ndarray, cfg: Config, where, what: str = "") -> None:
    """Refuse a start position outside the space the cable robot can reach: above the
    reflector (within its radius of the sphere centre), below the tower tops and inside the
    towers' circle. A far one would plan a switch of kilometres (and gigabytes)."""
    towers = cfg.geometry.towers
    top = float(towers[:, 2].min())
    ring = float(np.hypot(towers[:, 0], towers[:, 1]).min())
    r = float(np.linalg.norm(p))
    if not (r <= cfg.reflector_radius and p[2] <= top and math.hypot(p[0], p[1]) <= ring):
        at = ", ".join(f"{v:.6g}" for v in p)
        raise RequestError([where.problem(
            f"{what or 'the start position'} ({at}) m is outside the cable robot's workspace "
            f"(within {cfg.reflector_radius:g} m of the sphere centre, below the tower tops at "
            f"z = {top:g} m and within {ring:.4g} m of the axis); give a point near the focal "
            "surface")])


def load_end_state(path: Path, where) -> tuple[np.ndarray, float, int]:
    """(feed position, multibeam angle, last instant) at the end of an earlier plan, which
    must end at rest."""
    from ..errors import UsageError
    from ..output.reader import read_end_state
    try:
        p, angle, speed, t_end = read_end_state(path)
    except UsageError as exc:
        raise RequestError([where.problem(f"cannot use the earlier plan: {exc}; name a "
                                          "fastplan MCAP file that ends at rest")]) from None
    if speed > 1e-9:
        raise RequestError([where.problem(f"the earlier plan {str(path)!r} ends with the feed "
                                          f"moving at {speed * 1e3:.3f} mm/s; chain only plans "
                                          "that end at rest")])
    return p, angle, t_end


def _stages(obs: Observation, start_ns: int, res: Resolved, eop, pos, angle, rule, z=None,
            phase_known: bool = True):
    """An observation's own segments from ``start_ns`` and the switch that brings the feed
    from rest at ``pos`` to where they begin (planned from t = 0, to be shifted); with a
    vibration model the switch starts from the modelled state ``z`` (a still cabin if None;
    only its amplitude counts unless ``phase_known``: the switch may start later). The switch
    meets its budget by the observation's first data without counting on a hold after it:
    what a hold would let decay is the damping's to give, and plans stay within the limit
    undamped too where the time allows (docs/design.md, "Vibration")."""
    op = plan_observation(obs, start_ns, res, eop, rule, angle)
    vib = res.vibration
    budget = None
    if vib is not None:
        budget = vibration.SwitchBudget.at(
            vib, vib.zero() if z is None else z, np.full(vib.band.f_hz.size, op.pre_budget),
            (op.data_ns - op.ready_ns) / NS, phase_known)
    legs = switch(pos, op.p1, 0, angle, op.m1, res.config, obs.name, rule, budget)
    return op, legs, sum(s.end_ns - s.start_ns for s in legs)


def _earliest_start(obs, res, eop, pos, angle, rule, t_free: int, z=None) -> int:
    """Earliest whole second at which ``obs`` could start after the feed is free at
    ``t_free`` (its requested start being too early): a start t works when the switch fits,
    ``t_free + need(t) <= ready(t)``. The target moves on the sky meanwhile, so need and ready
    change with t: step up by the shortfall to a whole second that works, then narrow the
    whole seconds between it and the last one that does not down to one (regula falsi on the
    shortfall, which is nearly linear in t, with the Illinois correction and a bisection every
    third step, so that it ends in as many steps as bisection at worst and in two or three
    where the shortfall is smooth). Stepping alone overshoots when the target comes towards
    the feed (need falls as t grows): a 150 s shortfall at a slope of 0.03 s/s put the advice
    4-5 s late."""

    def shortfall(t: int) -> int:
        op, _, need = _stages(obs, t, res, eop, pos, angle, rule, z)
        return t_free + need - op.ready_ns

    lo = obs.start_ns // NS          # seconds; the requested start does not work
    hi, f_lo = lo, None
    for _ in range(20):
        short = shortfall(hi * NS)
        if short <= 0:
            f_hi = float(short)
            break
        lo, hi, f_lo = hi, hi + max(1, -(-short // NS)), float(short)
    if f_lo is None:
        return hi * NS
    step, last = 0, 0
    while hi - lo > 1:
        step += 1
        if step % 3 == 0 or f_lo <= f_hi:
            mid = (lo + hi) // 2
        else:
            guess = lo + (hi - lo) * f_lo / (f_lo - f_hi)
            mid = min(hi - 1, max(lo + 1, int(round(guess))))
        short = shortfall(mid * NS)
        if short <= 0:
            hi, f_hi = mid, float(short)
            f_lo = 0.5 * f_lo if last == 1 else f_lo
            last = 1
        else:
            lo, f_lo = mid, float(short)
            f_hi = 0.5 * f_hi if last == -1 else f_hi
            last = -1
    return hi * NS


def _continues(a: Observation, b: Observation) -> bool:
    """Whether ``b`` continues ``a`` without a stop: tracks of the same target with the same
    rotation, ``b`` starting the instant ``a`` ends."""
    return (a.mode == b.mode == "track" and a.target == b.target and a.rotation == b.rotation
            and a.end_ns is not None and b.start_ns == a.end_ns)


def _runs(observations) -> list[tuple[Observation, tuple[Observation, ...]]]:
    """The observations to plan one by one, as (observation, the request's observations it
    stands for): contiguous tracks of one target (a timing track split 16:00-16:02,
    16:02-16:04) become one track with no termination and start between them; its observing
    segment is split again at their boundaries (:func:`_split`)."""
    out: list[tuple[Observation, tuple[Observation, ...]]] = []
    for obs in observations:
        if out and _continues(out[-1][1][-1], obs):
            first, parts = out[-1]
            merged = replace(first, duration_s=(obs.end_ns - first.start_ns) / NS)
            if merged.end_ns == obs.end_ns:
                out[-1] = (merged, parts + (obs,))
                continue
        out.append((obs, (obs,)))
    return out


def _split(segments: list[Segment], parts: tuple[Observation, ...]) -> list[Segment]:
    """The segments of a merged run of tracks with each observing segment cut at the
    observations' boundaries and named after them; the termination belongs to the last."""
    if len(parts) == 1:
        return segments
    out = []
    for seg in segments:
        if seg.kind != "observe":
            last = seg.kind == "termination"
            out.append(replace(seg, observation=parts[-1].name) if last else seg)
            continue
        for p in parts:
            a, b = max(seg.start_ns, p.start_ns), min(seg.end_ns, p.end_ns)
            if a < b:
                out.append(replace(seg, start_ns=a, end_ns=b, observation=p.name, trace=None))
    return out


def _park(obs: Observation, t_free: int | None, pos, angle: float, prev_name, res: Resolved,
          z=None):
    """A park entry: the move to the park position (leaving at its ``start``, else when the
    feed is free at ``t_free``; None: the plan starts here) and the hold there until its
    ``until`` or for its ``duration``. Returns (segments, the instant the feed is free, and
    whether it may stay parked until the latest departure that reaches the next
    observation: a park with neither ``until`` nor ``duration``). With a vibration model the
    move starts from the modelled state ``z`` at ``t_free``."""
    cfg = res.config
    if t_free is None:
        if obs.start_ns is None:
            raise InfeasibleError(f"observation {obs.name!r}: a park that comes first needs a "
                                  "'start'", observation=obs.name)
        t_free = -(-obs.start_ns // res.period_ns) * res.period_ns
    depart = t_free if obs.start_ns is None else obs.start_ns
    if depart < t_free:
        raise InfeasibleError(
            f"observation {obs.name!r}: the park starts at {utc(depart, exact=True)}, before "
            f"{prev_name!r} has ended at {utc(t_free, exact=True)}; start it at "
            f"{utc(t_free, exact=True)} or later, or leave out its start", observation=obs.name)
    segs = [hold(pos, angle, t_free, depart, obs.name)] if depart > t_free else []
    if np.linalg.norm(np.asarray(pos) - cfg.park) > 1e-9:
        vib = res.vibration
        budget = None if vib is None else vibration.SwitchBudget.at(
            vib, vib.decay(z, (depart - t_free) / NS) if z is not None else vib.zero(),
            np.full(vib.band.f_hz.size, vibration.END_SHARE * vib.limit), 0.0)
        segs += switch(pos, cfg.park, depart, angle, angle, cfg, obs.name, res.rule, budget)
    arrive = segs[-1].end_ns if segs else depart
    leave = obs.until_ns if obs.until_ns is not None else (
        arrive + round(obs.duration_s * NS) if obs.duration_s is not None else None)
    if leave is None:
        return segs, arrive, True
    if leave < arrive:
        raise InfeasibleError(
            f"observation {obs.name!r}: the feed reaches the park position at "
            f"{utc(arrive, exact=True)}, after the park's 'until' ({utc(leave, exact=True)}); "
            f"put 'until' at {utc(-(-arrive // NS) * NS)} or later, or leave it out",
            observation=obs.name, mechanism="schedule", quantity="time",
            value=(leave - depart) / NS, limit=(arrive - depart) / NS)
    if leave > arrive:
        segs.append(hold(cfg.park, angle, arrive, leave, obs.name))
    return segs, leave, False


def _no_time(obs: Observation, prev_name: str, legs, need: int, ready: int, t_free: int,
             earliest: int, cfg: Config, prev_park: str | None) -> InfeasibleError:
    """The message for too little time between ``prev_name`` (free at ``t_free``) and
    ``obs``: what the switch takes and what sets it, how the time falls short, and what would
    work. ``prev_park``: "fixed" or "flexible" when the feed comes from a park."""
    from .stages import limit_words
    longest = max(legs, key=lambda s: s.end_ns - s.start_ns) if legs else None
    rigid = sum(s.info.get("rigid_s", s.duration_s) for s in legs)
    shaped = f" ({rigid:.1f} s for a rigid cabin)" if rigid < need / NS - 0.05 else ""
    part = "" if len(legs) == 1 else "its longest part: "
    why = f" ({part}{limit_words(longest, cfg)})" if longest is not None else ""
    start_s = (obs.start_ns - ready) / NS
    gap = (obs.start_ns - t_free) / NS
    ends = {"fixed": "leaves the park position", "flexible": "reaches the park position"}.get(
        prev_park, "ends (its termination included)")
    when = (f"{gap:.1f} s before {obs.name!r} starts" if gap >= 0 else
            f"{-gap:.1f} s after {obs.name!r} was to start")
    also = (f", or leave the park position by {utc((ready - need) // NS * NS)} ('until')"
            if prev_park == "fixed" else "")
    return InfeasibleError(
        f"observation {obs.name!r}: the switch from {prev_name!r} takes {need / NS:.1f} s"
        f"{shaped}{why} "
        f"and the start segment {start_s:.1f} s, {need / NS + start_s:.1f} s in all, but "
        f"{prev_name!r} {ends} at {utc(t_free, exact=True)}, {when}; the earliest start that "
        f"works is {utc(earliest, exact=True)}{also}",
        observation=obs.name, mechanism="schedule", quantity="time",
        value=(obs.start_ns - t_free) / NS, limit=(need + obs.start_ns - ready) / NS)


def eop_warnings(seen: list[tuple[str, astro.EarthOrientation]]) -> tuple[str, ...]:
    """One warning per Earth-orientation fallback among the observations' (name, values),
    naming the observations it concerns."""
    by_source: dict[str, list[str]] = {}
    for name, eop in seen:
        if "WARNING" in eop.source:
            by_source.setdefault(eop.source, []).append(name)
    out = []
    for source, names in by_source.items():
        text = source.removeprefix("WARNING: ")
        which = ", ".join(repr(n) for n in names)
        out.append(f"observation{'s' if len(names) > 1 else ''} {which}: {text}")
    return tuple(out)


def shape_warnings(config: Config, segments) -> tuple[str, ...]:
    """With ``profile_shape: paper``, one warning for all the segments whose ``info`` says a
    part of them was planned with the general solver (``general_solver``: what), counted by
    kind: where a boundary acceleration is not zero the paper's shape is not defined."""
    if config.profile_shape != "paper":
        return ()
    counts: dict[tuple[str, str], int] = {}
    for s in segments:
        what = s.info.get("general_solver")
        if what:
            counts[(what, s.kind)] = counts.get((what, s.kind), 0) + 1
    if not counts:
        return ()
    parts = ", ".join(f"the {what} of {n} {kind} segment{'s' if n > 1 else ''}"
                      for (what, kind), n in counts.items())
    return (f"profile_shape paper: {motion.FALLBACK} for {parts} (they join states that move "
            "with the sky)",)


def build_plan(request: Request, options: Options = Options(),
               end_state: Path | None = None, progress=None) -> tuple[Plan, Resolved]:
    """Plan a request (Fig. 5): for each observation a switch from where the feed rests, a hold
    if there is time to spare, the start segment, the observation, the termination; ``park``
    entries send the feed to the park position, where it stays until their ``until``, for
    their ``duration``, or else until the latest departure that reaches the next observation.
    Observations keep their requested start times; contiguous tracks of one target continue
    without a stop (:func:`_runs`). Earth-orientation fallbacks come back in
    ``plan.warnings``.

    ``end_state``: the earlier plan to chain from for ``start_from: {plan}``, instead of the
    path the request names (a batch plans it into its --out-dir). ``progress(done, total)``
    is called as the observations (runs of them, parks) are planned.
    """
    res = resolve(request, options)
    cfg = res.config
    rule = res.rule
    pos, angle, not_before = _initial_position(request, cfg, end_state)
    pos0, angle0 = np.asarray(pos, dtype=float).copy(), float(angle)
    segments: list[Segment] = []
    t_free: int | None = None
    prev_name = None
    prev_park: str | None = None     # the feed comes from a park: "fixed" or "flexible"
    eops: dict = {}            # observation name -> its Earth orientation (for /beams)
    # The modelled cabin oscillation after the segments so far (with a vibration model).
    follow = None if res.vibration is None else vibration.Follow(res.vibration, cfg, rule)

    def carried():
        return None if follow is None else follow.extend(segments)
    runs = _runs(request.observations)
    for k, (obs, parts) in enumerate(runs):
        if progress is not None:
            progress(k, len(runs))
        if obs.mode == "park":
            segs, t_free, flexible = _park(obs, t_free, pos, angle, prev_name, res, carried())
            eops[obs.name] = earth_orientation(request, res, segs[0].start_ns if segs
                                               else t_free)
            segments += segs
            pos, prev_name = cfg.park.copy(), obs.name
            prev_park = "flexible" if flexible else "fixed"
            continue
        eop = earth_orientation(request, res, obs.start_ns)
        for part in parts:
            eops[part.name] = eop
        if len(parts) > 1:
            for part in parts:      # so that a target out of reach names its observation
                check_track_zenith(part, part.start_ns, part.end_ns, res, eop)
        z = carried()
        # From a flexible park the switch leaves when it must: the phase of what the park
        # left is not known while it is planned.
        op, legs, need = _stages(obs, obs.start_ns, res, eop, pos, angle, rule, z,
                                 prev_park != "flexible")
        ready = op.ready_ns
        if t_free is None:
            t0 = ((ready - need) // res.period_ns) * res.period_ns
        elif prev_park == "flexible":
            t0 = ready - need      # stay parked as long as the next observation allows
        else:
            t0 = t_free
        if t_free is not None and (t0 < t_free or t0 + need > ready):
            earliest = _earliest_start(obs, res, eop, pos, angle, rule, t_free, z)
            raise _no_time(obs, prev_name, legs, need, ready, t_free, earliest, cfg, prev_park)
        if t_free is not None and t0 > t_free:
            segments.append(hold(pos, angle, t_free, t0, prev_name))
        legs = [shift(s, t0) for s in legs]
        segments += legs
        t_ready_free = legs[-1].end_ns if legs else t0
        if ready > t_ready_free:
            segments.append(hold(op.p1, op.m1, t_ready_free, ready, obs.name))
        segments += _split(op.segments, parts)
        pos, t_free = op.p2, op.end_ns
        angle, prev_name, prev_park = op.m2, parts[-1].name, None
    if progress is not None:
        progress(len(runs), len(runs))
    return _finished(request, res, segments, pos, angle, (pos0, angle0, not_before), eops,
                     follow)


def _finished(request: Request, res: Resolved, segments: list, pos, angle, chained, eops: dict,
              follow) -> tuple[Plan, Resolved]:
    """The plan of :func:`build_plan`'s segments: ended at rest on a grid instant, checked
    against the plan it chains from (``chained``: its end position, angle and instant) and
    the sample cap, with its metadata."""
    pos0, angle0, not_before = chained
    # The plan ends at rest on a grid instant, so that its last sample is its end state (and
    # a later plan can chain from it).
    end = segments[-1].end_ns
    last = -(-end // res.period_ns) * res.period_ns
    if last > end:
        segments.append(hold(pos, angle, end, last, segments[-1].observation))
    if not_before is not None and segments[0].start_ns < not_before:
        raise InfeasibleError(
            f"the plan would begin at {utc(segments[0].start_ns, exact=True)}, before the "
            f"earlier plan it starts from ends ({utc(not_before, exact=True)}); start the first "
            "observation "
            f"{(not_before - segments[0].start_ns) / NS:.1f} s later",
            observation=request.observations[0].name)
    observed = [(n, e) for n, e in eops.items() if n not in
                {o.name for o in request.observations if o.mode == "park"}]
    plan = Plan(tuple(segments), res.period_ns, {}, eops,
                eop_warnings(observed) + shape_warnings(res.config, segments),
                None if follow is None else follow.result(segments))
    first, n = plan.grid()
    if n > res.config.max_samples:
        raise RequestError([Problem(request.file, 0, 0, "", f"the plan would have {n} samples "
                                    f"per topic, over the limit of {res.config.max_samples}; "
                                    "lower the rate or raise resources.max_samples in the "
                                    "config")])
    meta = metadata(request, res, observed[0][1] if observed else
                    earth_orientation(request, res, plan.start_ns))
    if request.start_from.kind == "plan":
        meta["start_state"] = json.dumps({"position": pos0.tolist(), "multibeam": angle0,
                                          "t_ns": not_before}, separators=(",", ":"))
    return replace(plan, metadata={**meta, **_segment_metadata(res, plan)}), res


def _segment_metadata(res: Resolved, plan: Plan) -> dict:
    """``vibration`` (with a model) and ``segments_info``: what set each segment's duration."""
    out = {}
    if plan.vibration is not None:
        out["vibration"] = vibration.summary_json(res.vibration, plan.segments, plan.vibration)
    out["segments_info"] = json.dumps(
        [{"kind": s.kind, "observation": s.observation, **s.info} for s in plan.segments
         if s.info], sort_keys=True, separators=(",", ":"))
    return out


def beam_sky(plan: Plan, res: Resolved) -> BeamSky:
    """What ``/beams`` needs to put the receiver's beams on the ICRS sky: the config's receiver,
    the site, the plan's atmosphere and each observation's Earth orientation."""
    cfg = res.config
    return BeamSky(cfg.receiver, cfg.receiver.horns(cfg.focal_surface_radius), res.site,
                   res.atmosphere, plan.eop)


def metadata(request: Request, res: Resolved, eop: astro.EarthOrientation) -> dict:
    import erfa
    import mcap
    from .. import __version__
    atm = res.atmosphere
    return {
        "format_version": "1",
        "version": __version__,
        "request_sha256": request.sha256,
        "config_sha256": res.config.sha256(),
        "dut1_s": repr(eop.dut1_s),
        "polar_motion_x_arcsec": repr(math.degrees(eop.xp_rad) * 3600),
        "polar_motion_y_arcsec": repr(math.degrees(eop.yp_rad) * 3600),
        "eop_source": eop.source,
        "refraction": "on" if atm is not None else "off",
        "pressure_hpa": repr(atm.pressure_hpa) if atm else "",
        "temperature_c": repr(atm.temperature_c) if atm else "",
        "humidity": repr(atm.humidity) if atm else "",
        "rate_hz": repr(res.rate_hz),
        "numpy_version": np.__version__,
        "pyerfa_version": erfa.__version__,
        "mcap_version": getattr(mcap, "__version__", "unknown"),
        # (only when not the default, so that default plans keep their bytes)
        **({"profile_shape": res.config.profile_shape}
           if res.config.profile_shape != "optimal" else {}),
    }


# --------------------------------------------------------------------------------------------
# Setpoints


@dataclass(frozen=True)
class Setpoints:
    """Every mechanism's setpoint at N sample instants (SI, rad)."""

    t_ns: np.ndarray
    segment_index: np.ndarray   # (N,) index of each sample's segment in the plan
    segment: list
    observation: list
    limits: list
    feed_limit: np.ndarray      # (N, 3) speed, acceleration, jerk limits of each sample's segment
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray
    axis: np.ndarray            # (N, 3) the feed's own axis (the pointing is -p/|p|)
    illumination_angle: np.ndarray   # (N,) angle of the axis from the pointing, rad
    tilt_azimuth: np.ndarray
    tilt: np.ndarray
    torsion: np.ndarray
    zenith_angle: np.ndarray
    ra: np.ndarray              # NaN off observing segments
    dec: np.ndarray
    control_point: np.ndarray
    cabin_center: np.ndarray
    cabin_tilt_azimuth: np.ndarray
    cabin_tilt: np.ndarray
    cabin_omega: np.ndarray     # (N, 3) magnitudes of angular velocity, accel, jerk
    cabin_rates: np.ndarray     # (3, N, 3) the same as vectors (site frame)
    cabin_rotation: np.ndarray  # (N, 3, 3) R_C
    ab_rotation: np.ndarray     # (N, 3, 3) R_AB
    anchor_points: np.ndarray   # (N, 6, 3) cabin anchors, site frame
    catenary: object            # the ropes (kinematics.catenary.Catenary), arrays (N, 6)
    cable: np.ndarray           # (4, N, 6) chord lengths and three derivatives
    tensions: np.ndarray        # (N, 6) cabin-end catenary tensions, N (NaN: no equilibrium)
    tower_tensions: np.ndarray  # (N, 6) N
    unstrained: np.ndarray      # (N, 6) unstrained lengths a winch pays out, m
    sags: np.ndarray            # (N, 6) largest vertical chord-to-rope distance, m
    ab: np.ndarray              # (4, N, 2) theta_a, theta_b and three derivatives
    multibeam: np.ndarray       # (4, N) angle and three derivatives
    winch: object               # statics.RopeRates: payout rates and accelerations, tension
    #                             rates and power, (N, 6) each
    residual: np.ndarray | None = None   # (N,) modelled cabin oscillation, m (vibration.py)
    max_residual: float | None = None    # its limit while observing, m


def setpoints(plan: Plan, config: Config, t_ns: np.ndarray, rule) -> Setpoints:
    """Evaluate every segment on its samples and run the kinematics chain with the pose
    distribution ``rule`` (the one the plan was built with: ``Resolved.rule``)."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    n = t_ns.size
    idx = plan.segment_index(t_ns)
    p, v, a, j = (np.empty((n, 3)) for _ in range(4))
    mb = np.empty((4, n))
    feed_limit = np.empty((n, 3))
    ra, dec = np.full(n, np.nan), np.full(n, np.nan)
    kinds, names, limits = [None] * n, [None] * n, [None] * n
    for k in unique(idx):
        seg = plan.segments[k]
        sel = np.nonzero(idx == k)[0]
        fs = seg.feed.at(t_ns[sel])
        p[sel], v[sel], a[sel], j[sel] = fs.p, fs.v, fs.a, fs.j
        ms = seg.multibeam.at(t_ns[sel])
        mb[:, sel] = ms.angle, ms.rate, ms.accel, ms.jerk
        lim = config.feed_limits[seg.limits]
        feed_limit[sel] = lim.speed, lim.acceleration, lim.jerk
        if seg.sky is not None:
            ra[sel], dec[sel] = seg.sky.at(t_ns[sel])
        for i in sel.tolist():
            kinds[i], names[i], limits[i] = seg.kind, seg.observation, seg.limits
    ms = mechanism_states(p, v, a, j, config.geometry, rule, config.masses)
    pose, cable, ab, omega = ms.pose, ms.cable, ms.ab, ms.cabin_omega
    st, rates = ropes(ms, config, statics.TRAJECTORY_STRIDE)
    phi, theta, torsion = tilt_torsion_angles(pose.cabin_rotation @ pose.ab_rotation)
    s = feed_axis(p)          # the pointing
    axis = pose.axis
    return Setpoints(
        t_ns=t_ns, segment_index=idx, segment=kinds, observation=names, limits=limits,
        feed_limit=feed_limit, p=p, v=v, a=a, j=j,
        axis=axis, illumination_angle=np.arctan2(np.linalg.norm(np.cross(s, axis), axis=1),
                                                 np.sum(s * axis, axis=1)),
        tilt_azimuth=phi, tilt=theta, torsion=torsion,
        zenith_angle=np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2]), ra=ra, dec=dec,
        control_point=pose.control_point, cabin_center=pose.cabin_center,
        cabin_tilt_azimuth=pose.cabin_tilt_azimuth, cabin_tilt=pose.cabin_tilt,
        cabin_omega=omega, cabin_rates=ms.cabin_rates, cabin_rotation=pose.cabin_rotation, ab_rotation=pose.ab_rotation,
        anchor_points=pose.anchor_points, catenary=st.catenary, cable=cable,
        tensions=st.cabin_tension,
        tower_tensions=st.tower_tension, unstrained=st.unstrained_length, sags=st.sag, ab=ab,
        multibeam=mb, winch=rates,
        residual=None if plan.vibration is None else plan.vibration.at(t_ns),
        max_residual=None if plan.vibration is None else plan.vibration.max_residual)


def chunks(plan: Plan, config: Config, rule, size: int | None = None):
    """Setpoints over the whole sample grid, ``size`` (default CHUNK_SAMPLES) at a time."""
    size = CHUNK_SAMPLES if size is None else size
    first, n = plan.grid()
    for k0 in range(0, n, size):
        k = np.arange(k0, min(n, k0 + size), dtype=np.int64)
        yield setpoints(plan, config, first + k * plan.period_ns, rule)
