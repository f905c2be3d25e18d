"""Observation requests, format version 1 (docs/request-format.md).

A request is parsed from PyYAML's node tree (never ``safe_load``): each scalar keeps its raw
text, so ``05:34:31.94`` is a right ascension rather than YAML 1.1's base-60 float, and every
problem is reported with its 1-based line and column and field path, all of them at once.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from . import schema as S
from .config import ATMOSPHERE_KEYS, RATE_HZ, VIBRATION_FIELDS, Atmosphere, band_order
from ..errors import Problem, RequestError
from .loader import load_nodes
from ..units import NS, period_ns

# The characters source names use (B0329+54, 3C 48 written 3c48, NGC_1275.a, J1745-2900), none
# that breaks a file name or a shell command: no path separators, spaces or control
# characters, and no leading '.' (hidden files, '..') or '-' (read as an option).
NAME_PATTERN = r"[A-Za-z0-9_+][A-Za-z0-9._+-]{0,63}"
MAX_OBSERVATIONS = 1000


@dataclass(frozen=True)
class Where:
    """Position of a node in the request file, for error messages about valid-looking values."""

    file: str
    line: int
    column: int
    field: str

    def problem(self, message: str) -> Problem:
        return Problem(self.file, self.line, self.column, self.field, message)


@dataclass(frozen=True)
class Target:
    """ICRS coordinates (rad) with optional space motion (see astrometry.Target): proper motion
    ``pm_ra_cosdec``, ``pm_dec`` (rad/yr; mu_alpha* includes cos dec), ``parallax`` (rad),
    ``radial_velocity`` (m/s) at the Julian epoch ``epoch`` (years)."""

    ra: float
    dec: float
    pm_ra_cosdec: float = 0.0
    pm_dec: float = 0.0
    parallax: float = 0.0
    radial_velocity: float = 0.0
    epoch: float = 2000.0


@dataclass(frozen=True)
class Scan:
    """An on-the-fly map: rows along RA (constant Dec) or Dec (constant RA), true angles."""

    direction: str          # ra | dec
    speed: float            # rad/s on the sky along the row
    length: float           # rad on the sky
    rows: int
    spacing: float          # rad between adjacent rows at the map centre
    pattern: str            # zigzag | raster

    @property
    def row_duration_s(self) -> float:
        return self.length / self.speed


@dataclass(frozen=True)
class Off:
    """The off position of an on/off observation: offsets (true angles, east and north
    positive) from the target, or an absolute position."""

    ra_offset: float = 0.0
    dec_offset: float = 0.0
    target: Target | None = None


@dataclass(frozen=True)
class Observation:
    """One entry of a request's ``observations``, its quantities in SI and its times in ns
    since the Unix epoch (UTC)."""

    name: str
    mode: str                      # track | park
    start_ns: int | None           # start of useful data (park: optional departure time)
    duration_s: float | None
    target: Target | None
    rotation: float | str | None   # pattern's rotation on the sky, rad (east towards north),
    #                                "auto" (otf, drift), or None: the mechanism stays put
    where: Where
    scan: Scan | None = None       # otf, basketweave
    off: Off | None = None         # onoff
    on_time_s: float | None = None
    off_time_s: float | None = None
    cycles: int | None = None
    position: tuple[float, float] | None = None   # drift at a fixed (az, za), rad
    until_ns: int | None = None    # park: when the feed leaves the park position

    @property
    def end_ns(self) -> int | None:
        """End of useful data: exact for track and drift; for maps and on/off the sum of their
        observing time, a lower bound (the planner adds the transitions); for a park its
        ``until``, or ``start`` plus its ``duration`` (a lower bound: the move comes first)."""
        if self.until_ns is not None:
            return self.until_ns
        if self.start_ns is None:
            return None
        if self.duration_s is not None:
            return self.start_ns + round(self.duration_s * NS)
        if self.scan is not None:
            maps = 2 if self.mode == "basketweave" else 1
            return self.start_ns + round(maps * self.scan.rows * self.scan.row_duration_s * NS)
        if self.cycles is not None:
            return self.start_ns + round(self.cycles * (self.on_time_s + self.off_time_s) * NS)
        return None


@dataclass(frozen=True)
class StartFrom:
    """Where the feed is when the plan begins: the park position, a point (``xyz``, m), a
    direction (``az``, ``za``, rad) or the end of an earlier ``plan``."""

    kind: str                      # park | xyz | azza | plan
    xyz: tuple[float, float, float] | None = None
    az: float | None = None
    za: float | None = None
    plan: str | None = None
    where: Where | None = None


@dataclass(frozen=True)
class Request:
    """A parsed request: its file and bytes, what it asks of the config, and its
    observations."""

    file: str
    raw: bytes
    config: str
    config_where: Where | None
    rate_text: str | None
    period_ns: int | None
    dut1_s: float | None
    polar_motion: tuple[float, float] | None    # (xp, yp) rad
    atmosphere: Atmosphere | None | str          # None: not given; "none": no refraction
    start_from: StartFrom
    observations: tuple[Observation, ...] = field(default_factory=tuple)
    # None: the config's; "off": a rigid cabin; else the parsed mapping (band, damping_ratio,
    # max_residual: any of them, the config's for the others) with its position, "_where".
    vibration: dict | str | None = None

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.raw).hexdigest()


def _where(ctx: S.Ctx, node, path: str) -> Where:
    return Where(ctx.file, node.start_mark.line + 1, node.start_mark.column + 1, path)


class _WhereMap(S.Map):
    """A Map that also records the node's position (under the key ``_where``)."""

    def parse(self, node, path, ctx, seen=None):
        out = super().parse(node, path, ctx, seen)
        if isinstance(out, dict):
            out["_where"] = _where(ctx, node, path)
        return out


_NAME = S.String(pattern=NAME_PATTERN, max_length=64,
                 hint="use 1-64 letters, digits, '+', '-', '.' or '_', not starting with '.' "
                      "or '-'",
                 description="unique name: letters, digits, + - . _ (at most 64; not starting "
                             "with . or -)")
JULIAN_YEAR_S = 31557600.0
_PM_MAX = 20.0 * math.pi / 180 / 3600 / JULIAN_YEAR_S      # 20 arcsec/yr (Barnard's: 10.4)
_PM = S.Quantity("angular_rate", minimum=-_PM_MAX, maximum=_PM_MAX, example="10 mas/yr",
                 description="proper motion")


def _icrs_target(d, n) -> Target:
    # Proper motions are parsed as rad/s (SI) and kept as rad/yr, the unit ERFA uses.
    return Target(d["ra"], d["dec"],
                  d["pm_ra_cosdec"].si * JULIAN_YEAR_S if "pm_ra_cosdec" in d else 0.0,
                  d["pm_dec"].si * JULIAN_YEAR_S if "pm_dec" in d else 0.0,
                  d["parallax"].si if "parallax" in d else 0.0,
                  d["radial_velocity"].si if "radial_velocity" in d else 0.0,
                  float(d.get("epoch", 2000.0)))


def _galactic_target(d, n) -> Target:
    import erfa
    ra, dec = erfa.g2icrs(d["l"].si, d["b"].si)
    return Target(float(ra) % (2 * math.pi), float(dec))


_TARGET = S.OneOf((), (
    (frozenset({"ra", "dec"}), S.Map(
        {"ra": S.Angle("ra"), "dec": S.Angle("dec"), "pm_ra_cosdec": _PM, "pm_dec": _PM,
         "parallax": S.Quantity("angle", nonnegative=True, maximum=1e-5, example="2 mas"),
         "radial_velocity": S.Quantity("speed", minimum=-3e7, maximum=3e7,
                                       example="20 km/s"),
         "epoch": S.Epoch(minimum=1900.0, maximum=2100.0,
                          description="Julian epoch of the position: J2000, J2016.0 or 2016.0")},
        required=("ra", "dec"), build=_icrs_target,
        description="ICRS position, optionally with proper motion (mu_alpha* = dRA/dt cos dec), "
                    "parallax and radial velocity at a Julian epoch")),
    (frozenset({"l", "b"}), S.Map(
        {"l": S.Quantity("angle", example="184.5575 deg"),
         "b": S.Quantity("angle", minimum=-math.pi / 2, maximum=math.pi / 2,
                         example="-5.7843 deg")},
        required=("l", "b"), build=_galactic_target, description="galactic coordinates")),
), description="the source: {ra, dec, ...} (ICRS) or {l, b} (galactic)")
_DURATION = S.Quantity("duration", positive=True, minimum=1.0, maximum=7 * 86400.0,
                       example="20 min",
                       description="duration, e.g. '20 min'")
AUTO = "auto"
_ROTATION = S.KeywordOr((), S.Quantity(
    "angle", minimum=-2 * math.pi, maximum=2 * math.pi, example="23.4 deg",
    description="the 19-beam pattern's rotation on the sky, from east towards north (0: a beam "
                "row along RA, M02 east of M01)"),
    refused={AUTO: "'auto' is for otf and drift only; give an angle such as '23.4 deg' (FAST: "
                   "23.4 deg for RA rows, 53.4 deg for Dec rows)"})
_ROTATION_AUTO = S.KeywordOr((AUTO,), _ROTATION.spec,
                             description="the 19-beam pattern's rotation on the sky, from east "
                                         "towards north, or 'auto': the even rotation for the "
                                         "scan direction nearest the current one")

def _scan_fields(with_direction: bool) -> dict:
    fields = {
        # 0.01 arcsec/s: a 1 arcmin row would take 100 minutes; slower is no scan.
        "speed": S.Quantity("angular_rate", positive=True, minimum=math.radians(0.01 / 3600),
                            maximum=math.radians(1.0), example="15 arcsec/s",
                            description="scan speed on the sky"),
        "length": S.Quantity("angle", positive=True, maximum=math.radians(10.0),
                             example="30 arcmin", description="row length on the sky"),
        "rows": S.Number(integer=True, minimum=1, maximum=1000, description="number of rows"),
        "spacing": S.Quantity("angle", positive=True, maximum=math.radians(5.0),
                              example="21.66 arcmin", description="row spacing on the sky"),
        "pattern": S.Enum(("zigzag", "raster"), description="zigzag reverses each row; raster "
                          "flies back"),
    }
    if with_direction:
        fields = {"direction": S.Enum(("ra", "dec"), description="rows along RA or Dec"),
                  **fields}
    return fields


def _scan(d, n) -> Scan:
    return Scan(d.get("direction", "ra"), d["speed"].si, d["length"].si, int(d["rows"]),
                d["spacing"].si, d.get("pattern", "zigzag"))


_SCAN = S.Map(_scan_fields(True), required=("direction", "speed", "length", "rows", "spacing"),
              build=_scan, description="on-the-fly map")
_WEAVE = S.Map(_scan_fields(False), required=("speed", "length", "rows", "spacing"),
               build=_scan, description="basketweave: an RA map, then a Dec map")
_OFFSET = S.Quantity("angle", minimum=-math.radians(10), maximum=math.radians(10),
                     example="30 arcmin")
_OFF = S.OneOf((), (
    (frozenset({"ra_offset", "dec_offset"}),
     # A missing component is 0, as astronomers write it: {ra_offset: 30 arcmin}.
     S.Map({"ra_offset": _OFFSET, "dec_offset": _OFFSET}, required=(),
           build=lambda d, n: Off(d["ra_offset"].si if "ra_offset" in d else 0.0,
                                  d["dec_offset"].si if "dec_offset" in d else 0.0),
           description="offsets on the sky, east and north positive (a missing one is 0)")),
    (frozenset({"ra", "dec", "l", "b"}),
     S.Map({"ra": S.Angle("ra"), "dec": S.Angle("dec")}, required=("ra", "dec"),
           build=lambda d, n: Off(target=Target(d["ra"], d["dec"])),
           description="an absolute off position (ICRS)")),
), description="off position: {ra_offset, dec_offset} or {ra, dec}")
_POSITION = S.Map({"az": S.Quantity("angle", example="180 deg"),
                   "za": S.Quantity("angle", nonnegative=True, maximum=math.pi / 2,
                                    example="20 deg")},
                  required=("az", "za"), description="observed azimuth (north through east) "
                                                     "and zenith angle of the pointing")
_TIME_PART = S.Quantity("duration", positive=True, minimum=1.0, maximum=86400.0,
                        example="60 s")


def _park_check(d, node, path, ctx):
    if "until" in d and "duration" in d:
        ctx.fail(node, path, "a park takes 'until' (when the feed leaves park) or 'duration' "
                             "(how long it stays there), not both")
    if "until" in d and "start" in d and d["until"] <= d["start"]:
        ctx.fail(node, path, "the park's 'until' must come after its 'start'")


_NO_DURATION = "{mode} has no duration; it is {what}; remove it"
_MISPLACED_TRACK = {
    "position": "a track follows a target; to hold the feed at a fixed {az, za} while the sky "
                "drifts through, use mode: drift with 'position'",
    "scan": "a track has no scan; for a map use mode: otf (or basketweave) with 'scan'"}
_ROTATION_NEEDED = ("mode {alias} holds the multibeam at a position angle on the sky; add e.g. "
                    "'rotation: 23.4 deg', or use mode {plain} to leave the multibeam where it is")


def _drift_check(d, node, path, ctx):
    if ("target" in d) == ("position" in d):
        ctx.fail(node, path, "a drift needs either 'target' (drift through it, crossing the "
                             "beam centre half-way) or 'position' ({az, za}), not both")


OBSERVATION_SPEC = S.Tagged("mode", {
    "track": _WhereMap({"name": _NAME, "target": _TARGET, "start": S.Time(),
                        "duration": _DURATION, "rotation": _ROTATION},
                       required=("name", "target", "start", "duration"),
                       description="track a source for a duration", misplaced=_MISPLACED_TRACK),
    "otf": _WhereMap({"name": _NAME, "target": _TARGET, "start": S.Time(), "scan": _SCAN,
                      "rotation": _ROTATION_AUTO},
                     required=("name", "target", "start", "scan"),
                     description="on-the-fly map centred on the target; start = first row",
                     misplaced={"duration": _NO_DURATION.format(
                         mode="otf", what="rows x length / speed plus transitions")}),
    "drift": _WhereMap({"name": _NAME, "target": _TARGET, "position": _POSITION,
                        "start": S.Time(), "duration": _DURATION, "rotation": _ROTATION_AUTO},
                       required=("name", "start", "duration"), extra_check=_drift_check,
                       description="hold the feed still while the sky drifts through"),
    "onoff": _WhereMap({"name": _NAME, "target": _TARGET, "off": _OFF, "start": S.Time(),
                        "on_time": _TIME_PART, "off_time": _TIME_PART,
                        "cycles": S.Number(integer=True, minimum=1, maximum=1000),
                        "rotation": _ROTATION},
                       required=("name", "target", "off", "start", "on_time", "off_time",
                                 "cycles"),
                       description="on, off, on, off... tracks; start = the first on",
                       misplaced={"duration": _NO_DURATION.format(
                           mode="onoff", what="cycles x (on_time + off_time) plus the changes "
                                              "between them")}),
    "basketweave": _WhereMap({"name": _NAME, "target": _TARGET, "start": S.Time(),
                              "scan": _WEAVE, "rotation": _ROTATION},
                             required=("name", "target", "start", "scan"),
                             description="an RA map, then a Dec map of the same field",
                             misplaced={"duration": _NO_DURATION.format(
                                 mode="basketweave", what="2 x rows x length / speed plus "
                                                          "transitions")}),
    "park": _WhereMap({"name": _NAME, "start": S.Time(description="when the feed leaves for "
                                                                  "the park position"),
                       "until": S.Time(description="when the feed leaves the park position"),
                       "duration": S.Quantity("duration", positive=True,
                                              maximum=7 * 86400.0, example="30 min",
                                              description="how long the feed stays parked")},
                      required=("name",), extra_check=_park_check,
                      misplaced={"target": "a park sends the feed to the config's park "
                                           "position; it has no target"},
                      description="send the feed to the park position and keep it there"),
}, aliases={"Tracking": "track", "TrackingWithAngle": "track", "Drift": "drift",
            "DriftWithAngle": "drift", "OnOff": "onoff", "OnTheFlyMapping": "otf",
            "MultiBeamOTF": "otf", "BasketWeaving": "basketweave"},
    alias_requires={
        "TrackingWithAngle": (("rotation", _ROTATION_NEEDED.format(alias="TrackingWithAngle",
                                                                   plain="Tracking")),),
        "DriftWithAngle": (("rotation", _ROTATION_NEEDED.format(alias="DriftWithAngle",
                                                                plain="Drift")),)},
    description="one observation", build=lambda d: _observation(d))

_START_FROM = S.OneOf(("park",), (
    (frozenset({"x", "y", "z"}), _WhereMap({"x": S.Quantity("length"), "y": S.Quantity("length"),
                                           "z": S.Quantity("length")}, required=("x", "y", "z"))),
    (frozenset({"az", "za"}), _WhereMap({"az": S.Quantity("angle"),
                                        "za": S.Quantity("angle", nonnegative=True,
                                                           maximum=math.pi / 2)},
                                       required=("az", "za"))),
    (frozenset({"plan"}), _WhereMap({"plan": S.String()}, required=("plan",))),
), description="where the feed starts: park, {x, y, z}, {az, za} or {plan: FILE.mcap}")

REQUEST_SPEC = S.Map({
    "version": S.Number(integer=True, minimum=1, maximum=1, description="format version: 1"),
    "config": S.String(description="bundled config name (fast) or a path"),
    "rate": S.Quantity("frequency", positive=True, minimum=RATE_HZ[0], maximum=RATE_HZ[1],
                       period=True,
                       description="setpoint rate; its period must be a whole number of ns"),
    "dut1": S.Quantity("duration", minimum=-0.9, maximum=0.9, example="0.1 s",
                       description="UT1-UTC"),
    "polar_motion": S.Map({"x": S.Quantity("angle", minimum=-1e-5, maximum=1e-5,
                                           example="0.09 arcsec"),
                           "y": S.Quantity("angle", minimum=-1e-5, maximum=1e-5,
                                           example="0.35 arcsec")},
                          required=("x", "y"), description="polar motion"),
    "atmosphere": S.OneOf(("none",), ((frozenset({"pressure", "temperature", "humidity"}),
                                       ATMOSPHERE_KEYS),),
                          description="weather for refraction, or none"),
    "start_from": _START_FROM,
    "vibration": S.OneOf(("off",), ((frozenset(VIBRATION_FIELDS), _WhereMap(
        VIBRATION_FIELDS, extra_check=band_order)),),
        description="off (plan for a rigid cabin), or the config's vibration settings to "
                    "override, e.g. {max_residual: 2 mm}"),
    "observations": S.List(OBSERVATION_SPEC, min_items=1, max_items=MAX_OBSERVATIONS),
}, required=("version", "observations"), description="fastplan observation request, version 1")


def _start_from(value) -> StartFrom:
    if value is None or value == "park":
        return StartFrom("park")
    w = value["_where"]
    if "plan" in value:
        return StartFrom("plan", plan=value["plan"], where=w)
    if "x" in value:
        return StartFrom("xyz", xyz=(value["x"].si, value["y"].si, value["z"].si), where=w)
    return StartFrom("azza", az=value["az"].si, za=value["za"].si, where=w)


def _rotation(value) -> float | str | None:
    return value if value is None or value == AUTO else value.si


def _observation(d) -> Observation:
    pos = d.get("position")
    return Observation(name=d["name"], mode=d["_mode"], start_ns=d.get("start"),
                       duration_s=d["duration"].si if "duration" in d else None,
                       target=d.get("target"),
                       rotation=_rotation(d.get("rotation")),
                       where=d["_where"], scan=d.get("scan"), off=d.get("off"),
                       on_time_s=d["on_time"].si if "on_time" in d else None,
                       off_time_s=d["off_time"].si if "off_time" in d else None,
                       cycles=int(d["cycles"]) if "cycles" in d else None,
                       position=(pos["az"].si, pos["za"].si) if pos else None,
                       until_ns=d.get("until"))


def parse_request(data: bytes, file: str) -> Request:
    """Parse request bytes; raises :class:`RequestError` listing every problem found."""
    node = load_nodes(data, file)
    value, problems = S.run(REQUEST_SPEC, node, file)
    if value is not None:
        problems += _check(value, node, file)
    if problems:
        raise RequestError(sorted(problems, key=lambda p: (p.line, p.column)))
    rate = value.get("rate")
    pm = value.get("polar_motion")
    atm = value.get("atmosphere")
    if isinstance(atm, dict):
        atm = Atmosphere(atm["pressure"].si, atm["temperature"].si, float(atm["humidity"]))
    cfg_node = next((v for k, v in node.value if k.value == "config"), None)
    return Request(
        file=file, raw=data, config=value.get("config", "fast"),
        config_where=(Where(file, cfg_node.start_mark.line + 1, cfg_node.start_mark.column + 1,
                            "config") if cfg_node is not None else None),
        rate_text=f"{float(rate.number):g} {rate.unit}" if rate else None,
        period_ns=period_ns(rate) if rate else None,
        dut1_s=value["dut1"].si if "dut1" in value else None,
        polar_motion=(pm["x"].si, pm["y"].si) if pm else None,
        atmosphere=atm, start_from=_start_from(value.get("start_from")),
        observations=tuple(value["observations"]), vibration=value.get("vibration"))


def _check(value, root, file) -> list[Problem]:
    """Checks across fields: unique names, time order and overlaps."""
    problems: list[Problem] = []
    seen: dict[str, Observation] = {}
    previous: Observation | None = None
    for i, obs in enumerate(value["observations"]):
        w = obs.where
        if obs.name in seen:
            problems.append(Problem(file, w.line, w.column, f"observations[{i}].name",
                                    f"duplicate name {obs.name!r} (also observation line "
                                    f"{seen[obs.name].where.line}); names must be unique"))
        seen.setdefault(obs.name, obs)
        if previous is not None and obs.start_ns is not None:
            prev_end = previous.end_ns if previous.end_ns is not None else previous.start_ns
            if prev_end is not None and obs.start_ns < prev_end:
                what = "starts before" if obs.start_ns < (previous.start_ns or 0) else "overlaps"
                problems.append(Problem(file, w.line, w.column, f"observations[{i}].start",
                                        f"{obs.name!r} {what} {previous.name!r}; observations "
                                        f"must be listed in time order without overlap"))
        if obs.start_ns is not None:
            previous = obs
        elif obs.mode == "park":
            previous = obs
    return problems


def read_request(path: Path) -> Request:
    """Read and parse a request file (the only place requests are read from disk); ``-``
    reads standard input. Regular files only, their size checked before reading."""
    import sys

    from .. import files
    from .loader import MAX_FILE_BYTES
    try:
        if str(path) == "-":
            return parse_request(files.read_stream(sys.stdin.buffer, MAX_FILE_BYTES,
                                                   "a request"), "<stdin>")
        data = files.read_regular(path, MAX_FILE_BYTES, "a request")
    except files.TooLarge as exc:
        raise RequestError([Problem(str(path), 0, 0, "", f"{exc}; split it")]) from None
    except files.Unreadable as exc:
        raise RequestError([Problem(str(path), 0, 0, "", f"cannot read request: {exc}")]) \
            from None
    return parse_request(data, str(path))
