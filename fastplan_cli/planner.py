"""From a parsed request and a configuration to a :class:`~fastplan_cli.timeline.Plan`, and
from a plan to the setpoints of every mechanism at the sample instants.

Options are resolved once, at the top, with the precedence command-line flags > request fields
> config file > built-in defaults.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import astrometry as astro
from . import iers
from .config import Config, load_config
from .errors import InfeasibleError, Problem, RequestError
from .kinematics import chain
from .kinematics.rates import taylor_derivatives
from .kinematics.rotations import tilt_torsion_angles
from .paths import ChebyshevPath
from .request import Observation, Request
from .stages import observe_track
from .timeline import NS, Plan, Segment

CHUNK_SAMPLES = 20_000
STENCIL_S = 1.0          # step of the Taylor stencil for mechanism rates (kinematics/rates.py)
LIMIT_SLACK = 1e-9       # relative slack of limit checks on sampled output (float rounding)


@dataclass(frozen=True)
class Options:
    """Command-line overrides (``None``: not given)."""

    config: str | None = None
    rate_hz: float | None = None
    iers: Path | None = None


@dataclass(frozen=True)
class Resolved:
    config: Config
    period_ns: int
    rate_hz: float
    atmosphere: astro.Atmosphere | None
    eop_table: iers.IersTable | None
    eop_source: str
    site: astro.Site


def _utc(t_ns: int) -> str:
    t = _dt.datetime.fromtimestamp(t_ns // NS, _dt.timezone.utc)
    return t.strftime("%Y-%m-%dT%H:%M:%SZ")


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
            raise RequestError([w.problem(p.message) for p in exc.problems]) from None
    if options.rate_hz is not None:
        period = 1e9 / options.rate_hz
        if not (options.rate_hz > 0 and abs(period - round(period)) < 1e-6):
            raise RequestError([Problem("--rate-hz", 0, 0, "", f"{options.rate_hz:g} Hz has a "
                                        "period that is not a whole number of ns; use e.g. 10, "
                                        "8 or 2")])
        period_ns = int(round(period))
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
        if options.iers is not None:
            try:
                table = iers.load_finals2000a(options.iers)
            except OSError as exc:
                raise RequestError([Problem(str(options.iers), 0, 0, "", f"cannot read IERS "
                                            f"table: {exc.strerror}")]) from None
        else:
            table = iers.bundled_astropy_table()
            if table is not None:
                # Name the package version, not its install path, so plans do not depend on
                # where the environment lives.
                from importlib.metadata import version
                table = replace(table, source="astropy-iers-data "
                                f"{version('astropy-iers-data')} finals2000A.all")
        source = table.source if table is not None else \
            "none: UT1-UTC and polar motion taken as 0 (WARNING: give dut1 and polar_motion " \
            "or an IERS table with --iers; |UT1-UTC| reaches 0.9 s, 13 arcsec of hour angle)"
    site = astro.Site(config.longitude, config.latitude, config.height)
    return Resolved(config, period_ns, 1e9 / period_ns, atmosphere, table, source, site)


def earth_orientation(request: Request, res: Resolved, t_ns: int) -> astro.EarthOrientation:
    """UT1-UTC and polar motion at ``t_ns``: request values first, then the table, else 0."""
    dut1, pm = request.dut1_s, request.polar_motion
    tab = None
    if (dut1 is None or pm is None) and res.eop_table is not None:
        try:
            tab = res.eop_table.orientation_at(t_ns)
        except iers.EopRangeError:
            tab = None
    d = dut1 if dut1 is not None else (tab.dut1_s if tab else 0.0)
    xp, yp = pm if pm is not None else ((tab.xp_rad, tab.yp_rad) if tab else (0.0, 0.0))
    src = "request" if dut1 is not None and pm is not None else \
        (tab.source if tab else res.eop_source)
    return astro.EarthOrientation(d, xp, yp, src)


def _target(obs: Observation) -> astro.Target:
    return astro.Target(obs.target.ra, obs.target.dec)


def _check_zenith(obs: Observation, track: astro.Track, res: Resolved,
                  eop: astro.EarthOrientation):
    limit = res.config.max_zenith_angle
    n = max(2, int((obs.end_ns - obs.start_ns) / (10 * NS)) + 1)
    t = np.linspace(obs.start_ns, obs.end_ns, n).round().astype(np.int64)
    _, zd = track.observed(t)
    if zd.max() <= limit:
        return
    k = int(np.argmax(zd > limit))
    day = obs.start_ns - obs.start_ns % (86400 * NS)
    windows = astro.windows_within(_target(obs), day, day + 86400 * NS, res.site, eop,
                                   res.atmosphere, limit)
    if windows:
        when = ", ".join(f"{_utc(a)[11:19]} to {_utc(b)[11:19]}" for a, b in windows)
        hint = f"that day ({_utc(day)[:10]}) it is within the limit from {when} UTC"
    else:
        hint = f"it never comes within the limit on {_utc(day)[:10]}"
    raise InfeasibleError(
        f"observation {obs.name!r}: the target is at zenith angle "
        f"{math.degrees(zd[k]):.2f} deg at {_utc(int(t[k]))}, beyond the "
        f"{math.degrees(limit):g} deg limit; {hint}",
        observation=obs.name, mechanism="feed", quantity="zenith_angle",
        value=float(zd[k]), limit=limit)


def build_plan(request: Request, options: Options = Options()) -> tuple[Plan, Resolved]:
    """Plan a request: the segments and everything recorded in the metadata."""
    res = resolve(request, options)
    cfg = res.config
    segments: list[Segment] = []
    first_eop = None
    for obs in request.observations:
        if obs.mode != "track":
            raise InfeasibleError(f"observation {obs.name!r}: mode {obs.mode!r} is not "
                                  f"supported by this version", observation=obs.name)
        eop = earth_orientation(request, res, obs.start_ns)
        first_eop = first_eop or eop
        margin = 0
        track = astro.prepare_track(_target(obs), obs.start_ns - margin, obs.end_ns + margin,
                                    res.site, eop, res.atmosphere)
        _check_zenith(obs, track, res, eop)
        path = ChebyshevPath.fit(track.direction, obs.start_ns - margin, obs.end_ns + margin)
        segments.append(observe_track(obs.name, obs.target, obs.start_ns, obs.end_ns, path,
                                      cfg.focal_surface_radius, 0.0))
    plan = Plan(tuple(segments), res.period_ns, {})
    first, n = plan.grid()
    if n > cfg.max_samples:
        raise RequestError([Problem(request.file, 0, 0, "", f"the plan would have {n} samples "
                                    f"per topic, over the limit of {cfg.max_samples}; lower "
                                    "the rate or raise resources.max_samples in the config")])
    meta = metadata(request, res, first_eop)
    return replace(plan, metadata=meta), res


def metadata(request: Request, res: Resolved, eop: astro.EarthOrientation) -> dict:
    import erfa
    import mcap
    from . import __version__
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
    }


# --------------------------------------------------------------------------------------------
# Setpoints


@dataclass(frozen=True)
class Setpoints:
    """Every mechanism's setpoint at N sample instants (SI, rad)."""

    t_ns: np.ndarray
    segment: list
    observation: list
    limits: list
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray
    axis: np.ndarray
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
    cabin_omega: np.ndarray     # (N, 3, 3) magnitudes of angular velocity, accel, jerk
    cable: np.ndarray           # (4, N, 6) chord lengths and three derivatives
    ab: np.ndarray              # (4, N, 2) theta_a, theta_b and three derivatives
    multibeam: np.ndarray       # (4, N) angle and three derivatives


def _chain_columns(geometry: chain.Geometry):
    def g(q: np.ndarray) -> np.ndarray:
        pose = chain.inverse(q, geometry)
        return np.concatenate([pose.cable_lengths, pose.theta_a[:, None], pose.theta_b[:, None],
                               pose.cabin_rotation.reshape(-1, 9)], axis=1)
    return g


def _vee(M: np.ndarray) -> np.ndarray:
    return 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                           M[:, 1, 0] - M[:, 0, 1]], axis=1)


def setpoints(plan: Plan, config: Config, t_ns: np.ndarray) -> Setpoints:
    """Evaluate every segment on its samples and run the kinematics chain."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    n = t_ns.size
    idx = plan.segment_index(t_ns)
    p, v, a, j = (np.empty((n, 3)) for _ in range(4))
    mb = np.empty((4, n))
    ra, dec = np.full(n, np.nan), np.full(n, np.nan)
    kinds, names, limits = [None] * n, [None] * n, [None] * n
    for k in np.unique(idx):
        seg = plan.segments[k]
        sel = np.nonzero(idx == k)[0]
        fs = seg.feed(t_ns[sel])
        p[sel], v[sel], a[sel], j[sel] = fs.p, fs.v, fs.a, fs.j
        ms = seg.multibeam(t_ns[sel])
        mb[:, sel] = ms.angle, ms.rate, ms.accel, ms.jerk
        if seg.sky is not None:
            ra[sel], dec[sel] = seg.sky(t_ns[sel])
        for i in sel.tolist():
            kinds[i], names[i], limits[i] = seg.kind, seg.observation, seg.limits
    geometry = config.geometry
    pose = chain.inverse(p, geometry)
    c0, c1, c2, c3 = taylor_derivatives(_chain_columns(geometry), p, v, a, j, STENCIL_S)
    cable = np.stack([pose.cable_lengths, c1[:, :6], c2[:, :6], c3[:, :6]])
    ab = np.stack([np.stack([pose.theta_a, pose.theta_b], 1), c1[:, 6:8], c2[:, 6:8],
                   c3[:, 6:8]])
    # Cabin angular velocity, acceleration and jerk from derivatives of R_C (site frame):
    # w^ = R' R^T, and the skew parts of R'' R^T and R''' R^T + R'' R'^T give w' and w''.
    R = pose.cabin_rotation
    R1, R2, R3 = (c[:, 8:].reshape(-1, 3, 3) for c in (c1, c2, c3))
    Rt = np.swapaxes(R, 1, 2)
    w = _vee(R1 @ Rt)
    w1 = _vee(R2 @ Rt)
    w2 = _vee(R3 @ Rt + R2 @ np.swapaxes(R1, 1, 2))
    omega = np.stack([np.linalg.norm(w, axis=1), np.linalg.norm(w1, axis=1),
                      np.linalg.norm(w2, axis=1)], axis=1)
    phi, theta, torsion = tilt_torsion_angles(pose.cabin_rotation @ pose.ab_rotation)
    s = pose.axis
    return Setpoints(
        t_ns=t_ns, segment=kinds, observation=names, limits=limits, p=p, v=v, a=a, j=j,
        axis=s, tilt_azimuth=phi, tilt=theta, torsion=torsion,
        zenith_angle=np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2]), ra=ra, dec=dec,
        control_point=pose.control_point, cabin_center=pose.cabin_center,
        cabin_tilt_azimuth=pose.cabin_tilt_azimuth, cabin_tilt=pose.cabin_tilt,
        cabin_omega=omega, cable=cable, ab=ab, multibeam=mb)


def chunks(plan: Plan, config: Config, size: int = CHUNK_SAMPLES):
    """Setpoints over the whole sample grid, ``size`` samples at a time."""
    first, n = plan.grid()
    for k0 in range(0, n, size):
        k = np.arange(k0, min(n, k0 + size), dtype=np.int64)
        yield setpoints(plan, config, first + k * plan.period_ns)
