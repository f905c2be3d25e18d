"""The telescope configuration: every number the planner uses, resolved once into SI.

A configuration is a YAML file (``configs/fast.yaml`` is the bundled default, shipped in the
wheel as ``fastplan_cli.configs``). ``load_config`` parses it with the same schema machinery as
requests (file, line, column and field in every error) into a frozen :class:`Config`.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import schema as S
from ..errors import Problem, RequestError
from ..mechanisms.chain import FeedOrientation, Geometry
from ..mechanisms.statics import MassModel, Part
from ..sky.beams import Receiver
from . import limits
from .limits import LimitTable
from .loader import load_nodes

BUNDLED = ("fast",)

# Setpoint rates a plan may have (request, config default and --rate-hz alike), Hz.
RATE_HZ = (0.1, 1000.0)


@dataclass(frozen=True)
class AxisLimits:
    """Limits of one axis or vector magnitude: speed, acceleration, jerk (SI; rad for angles)."""

    speed: float
    acceleration: float
    jerk: float

    def as_dict(self) -> dict:
        return {"speed": self.speed, "acceleration": self.acceleration, "jerk": self.jerk}


@dataclass(frozen=True)
class MechanismLimits:
    """A rotary mechanism: position range (|angle| <= range, rad) and its rate limits."""

    range: float
    limits: AxisLimits

    def as_dict(self) -> dict:
        return {"range": self.range, **self.limits.as_dict()}


@dataclass(frozen=True)
class WinchLimits:
    """Each winch's limits (SI): payout rate and acceleration (of the unstrained rope length),
    tower-end tension rate, and power (tension x payout rate, either sign)."""

    payout_rate: float          # m/s
    payout_acceleration: float  # m/s^2
    tension_rate: float         # N/s
    power: float                # W

    def as_dict(self) -> dict:
        return {"payout_rate": self.payout_rate, "payout_acceleration": self.payout_acceleration,
                "tension_rate": self.tension_rate, "power": self.power}


@dataclass(frozen=True)
class Atmosphere:
    """The weather refraction is computed for: pressure (hPa), temperature (deg C) and
    relative humidity (0-1)."""

    pressure_hpa: float
    temperature_c: float
    humidity: float


@dataclass(frozen=True)
class Vibration:
    """The cabin's suspension modes to keep still (issue 13): every frequency of the band, one
    damping ratio, and the largest residual oscillation allowed while observing."""

    band_hz: tuple[float, float]
    damping_ratio: float
    max_residual: float         # m

    def as_dict(self) -> dict:
        return {"band_hz": list(self.band_hz), "damping_ratio": self.damping_ratio,
                "max_residual": self.max_residual}


@dataclass(frozen=True)
class Config:
    """A telescope configuration resolved into SI (the module docstring)."""

    name: str
    longitude: float            # rad, east positive
    latitude: float             # rad
    height: float               # m above WGS84
    reflector_radius: float     # m
    reflector_aperture: float | None  # m, diameter of the reflector's rim (drawings only)
    focal_surface_radius: float  # m
    max_zenith_angle: float     # rad
    full_gain_zenith_angle: float  # rad: beyond it the illuminated aperture leaves the dish
    geometry: Geometry          # with the feed orientation (radial or back-illumination)
    cabin_mass: float           # kg, everything the cables carry (masses.total)
    masses: MassModel           # the parts, whose centre of mass moves with the A-B angles
    cable_linear_density: float  # kg/m
    cable_ea: float             # N
    tension_min: float          # N
    tension_max: float          # N
    gravity: float              # m/s^2
    tension_check: str          # error | warn
    pose_rule: str
    soft_min_width: float       # N, smoothness of the 'optimal' rule's soft minimum
    cabin: MechanismLimits      # range = max tilt
    ab_rotator: MechanismLimits
    multibeam: MechanismLimits
    winch: WinchLimits
    feed_limits: dict           # segment kind -> AxisLimits
    rate_hz_text: str           # default rate as written, e.g. "10 Hz"
    period_ns: int
    atmosphere: Atmosphere
    wavelength: float           # m
    iers_table: str | None      # path of a finals2000A file (resolved against the config's)
    park: np.ndarray            # (3,) m
    receiver: Receiver          # the 19-beam receiver's layout on the sky
    max_samples: int
    source: str                 # where it came from (bundled name or path)
    raw: bytes                  # the file's bytes
    vibration: Vibration | None = None   # None: plan for a rigid cabin (vibration: off)
    profile_shape: str = "optimal"      # optimal | paper (motion/shapes.py)
    # Every limit above as one table (input/limits.py), derived from the fields at
    # construction (dataclasses.replace builds it anew).
    limit_table: LimitTable = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "limit_table", limits.build(
            feed_limits=self.feed_limits, max_zenith_angle=self.max_zenith_angle,
            cabin=self.cabin, ab_rotator=self.ab_rotator, multibeam=self.multibeam,
            winch=self.winch, tension_min=self.tension_min, tension_max=self.tension_max))

    def to_json(self) -> dict:
        """The resolved configuration in SI, as attached to every plan (``config.json``)."""
        g = self.geometry
        return {
            "name": self.name,
            "site": {"longitude": self.longitude, "latitude": self.latitude,
                     "height": self.height},
            "reflector_radius": self.reflector_radius,
            "reflector_aperture": self.reflector_aperture,
            "focal_surface_radius": self.focal_surface_radius,
            "max_zenith_angle": self.max_zenith_angle,
            "full_gain_zenith_angle": self.full_gain_zenith_angle,
            "feed_orientation": g.orientation.to_json(),
            "towers": g.towers.tolist(), "anchors": g.anchors.tolist(),
            "ab_offset": g.ab_offset.tolist(), "feed_offset": g.feed_offset.tolist(),
            "ab_alpha": g.ab_alpha,
            "cabin_mass": self.cabin_mass, "masses": self.masses.to_json(),
            "cable_linear_density": self.cable_linear_density, "cable_ea": self.cable_ea,
            "tension_min": self.tension_min, "tension_max": self.tension_max,
            "gravity": self.gravity, "tension_check": self.tension_check,
            "pose_distribution": {"rule": self.pose_rule, "fraction": g.cabin_fraction,
                                  "soft_min_width": self.soft_min_width},
            "limits": {
                "feed": {k: v.as_dict() for k, v in self.feed_limits.items()},
                "cabin": {"max_tilt": self.cabin.range, **self.cabin.limits.as_dict()},
                "ab_rotator": self.ab_rotator.as_dict(),
                "multibeam": self.multibeam.as_dict(),
                "winch": self.winch.as_dict(),
            },
            "period_ns": self.period_ns,
            "atmosphere": {"pressure_hpa": self.atmosphere.pressure_hpa,
                           "temperature_c": self.atmosphere.temperature_c,
                           "humidity": self.atmosphere.humidity},
            "wavelength": self.wavelength,
            "iers_table": self.iers_table,
            "park": self.park.tolist(),
            "receiver": {"names": list(self.receiver.names),
                         "offsets": self.receiver.offsets.tolist(),
                         "beam_spacing": self.receiver.spacing,
                         "half_power_width": self.receiver.half_power_width},
            "max_samples": self.max_samples,
            **({"vibration": self.vibration.as_dict()} if self.vibration else {}),
            # (only when not the default, so that default plans keep their bytes)
            **({"profile_shape": self.profile_shape} if self.profile_shape != "optimal" else {}),
            "frames": "site: origin sphere centre, x east, y north, z up; control_point = "
                      "cabin_center + R_C ab_offset; feed = control_point + R_C R_AB feed_offset;"
                      " R_C = Rz(phi_C) Ry(theta_C) Rz(-phi_C); R_AB = Rz(alpha) Ry(theta_a) "
                      "Rx(theta_b) Rz(-alpha); cable i from cabin_center + R_C anchors[i] to "
                      "towers[i]",
        }

    def json_bytes(self, extra: dict | None = None) -> bytes:
        return json.dumps({**self.to_json(), **(extra or {})}, sort_keys=True,
                          separators=(",", ":")).encode()

    def sha256(self) -> str:
        return hashlib.sha256(self.json_bytes()).hexdigest()


def _axis(description=""):
    # Floors far below any real feed's limits (FAST's are 50-400 mm/s, 10-25 mm/s^2): a limit
    # below them would make a switch across the cap take longer than any plan may last.
    return S.Map({"speed": S.Quantity("speed", positive=True, minimum=1e-3),
                  "acceleration": S.Quantity("acceleration", positive=True, minimum=1e-4),
                  "jerk": S.Quantity("jerk", positive=True, minimum=1e-5)},
                 required=("speed", "acceleration", "jerk"), description=description)


def _mech(with_range: str):
    return S.Map({with_range: S.Quantity("angle", positive=True),
                  "rate": S.Quantity("angular_rate", positive=True),
                  "acceleration": S.Quantity("angular_acceleration", positive=True),
                  "jerk": S.Quantity("angular_jerk", positive=True)},
                 required=(with_range, "rate", "acceleration", "jerk"))


ATMOSPHERE_KEYS = S.Map({"pressure": S.Quantity("pressure_hpa", nonnegative=True, maximum=1100.0),
                     "temperature": S.Quantity("temperature_c", minimum=-50.0, maximum=60.0),
                     "humidity": S.Number(minimum=0.0, maximum=1.0)},
                    required=("pressure", "temperature", "humidity"))

def band_order(value, node, path, ctx):
    if "band" not in value:
        return
    lo, hi = value["band"]
    if not lo.si < hi.si:
        band = next((v for k, v in node.value if k.value == "band"), node)
        ctx.fail(band, f"{path}.band", "the band's first frequency must be below its second; "
                 "write e.g. [0.12 Hz, 0.2 Hz]")


VIBRATION_FIELDS = {
    "band": S.List(S.Quantity("frequency", positive=True, example="0.12 Hz"), min_items=2,
                   max_items=2, description="[lowest, highest] suspension frequency"),
    "damping_ratio": S.Number(minimum=0.0, maximum=0.5),
    "max_residual": S.Quantity("length", positive=True, example="1 mm",
                               description="largest modelled cabin oscillation while observing"),
}
VIBRATION_SPEC = S.OneOf(("off",), ((frozenset(VIBRATION_FIELDS), S.Map(
    VIBRATION_FIELDS, required=tuple(VIBRATION_FIELDS), extra_check=band_order)),),
    description="the cabin's suspension modes to keep still, or off (a rigid cabin)")


BEAM_NAMES = tuple(f"M{k:02d}" for k in range(1, 20))
_RECEIVER = S.Map({
    "beam_spacing": S.Quantity("angle", positive=True, maximum=math.radians(1.0)),
    "half_power_width": S.Quantity("angle", positive=True, maximum=math.radians(1.0)),
    "beams": S.Map({k: S.Vector(2, description="[east, north] offset from M01 at rotation 0, "
                                               "in beam spacings") for k in BEAM_NAMES},
                   required=BEAM_NAMES)},
    required=("beam_spacing", "half_power_width", "beams"))

_PART = S.Map({"name": S.String(pattern=r".{1,64}", hint="a short name"),
               "frame": S.Enum(("cabin", "rotator")),
               "mass": S.Quantity("mass", positive=True),
               "position_m": S.Vector(3, description="centre of mass of the part: cabin frame "
                                      "from the anchor-plane centre, or rotator frame from the "
                                      "A-B centre")},
              required=("name", "frame", "mass", "position_m"))

class _IlluminationTable(S.List):
    """``[zenith angle, back-illumination angle]`` rows in degrees: zenith angles increasing,
    the first angle 0 (no back-illumination up to there)."""

    def parse(self, node, path, ctx):
        rows = super().parse(node, path, ctx)
        za = [r[0] for r in rows]
        if any(b <= a for a, b in zip(za, za[1:])):
            ctx.fail(node, path, "zenith angles must increase down the table, e.g. "
                                 "[[26.4, 0], [30, 15], [35, 21], [40, 26]]")
        if rows[0][1] != 0.0:
            ctx.fail(node, path, f"the first row's angle must be 0 (back-illumination starts "
                                 f"there), not {rows[0][1]:g}; e.g. [{rows[0][0]:g}, 0]")
        if any(not 0.0 <= r[1] < 90.0 for r in rows):
            ctx.fail(node, path, "back-illumination angles must lie in [0, 90) deg")
        return rows


def _orientation_check(d, node, path, ctx):
    if d.get("feed_orientation") == "back_illumination" and "back_illumination_deg" not in d:
        ctx.fail(node, "back_illumination_deg", "feed_orientation: back_illumination needs "
                 "the table back_illumination_deg, e.g. [[26.4, 0], [30, 15], [35, 21], "
                 "[40, 26]]; or write feed_orientation: radial")


SEGMENT_LIMIT_KINDS = ("observe", "start", "termination", "transition", "switch")
PROFILE_SHAPES = ("optimal", "paper")       # motion.SHAPES

_ab = _mech("range")
_ab.fields = {"alpha": S.Quantity("angle"), **_ab.fields}

CONFIG_SPEC = S.Map({
    "version": S.Number(integer=True, minimum=1, maximum=1),
    "name": S.String(pattern=r"[A-Za-z0-9._-]{1,64}", hint="use letters, digits, . _ -"),
    "site": S.Map({"longitude": S.Quantity("angle", minimum=-math.pi, maximum=2 * math.pi),
                   "latitude": S.Quantity("angle", minimum=-math.pi / 2, maximum=math.pi / 2),
                   "height": S.Quantity("length")}, required=("longitude", "latitude", "height")),
    "reflector": S.Map({"radius": S.Quantity("length", positive=True),
                        "aperture": S.Quantity("length", positive=True),
                        "focal_surface_radius": S.Quantity("length", positive=True),
                        "max_zenith_angle": S.Quantity("angle", positive=True,
                                                       maximum=math.radians(60)),
                        "full_gain_zenith_angle": S.Quantity("angle", nonnegative=True,
                                                             maximum=math.radians(60))},
                       required=("radius", "focal_surface_radius", "max_zenith_angle",
                                 "full_gain_zenith_angle")),
    "feed_orientation": S.Enum(("radial", "back_illumination")),
    "back_illumination_deg": _IlluminationTable(S.Vector(2), min_items=2, description=(
        "[zenith angle, back-illumination angle] rows, deg")),
    "cable_robot": S.Map({
        "towers_m": S.Matrix(6, 3), "anchors_m": S.Matrix(6, 3),
        "ab_offset_m": S.Vector(3), "feed_offset_m": S.Vector(3),
        "cable_linear_density": S.Quantity("linear_density", positive=True),
        "cable_ea": S.Quantity("force", positive=True),
        "tension_min": S.Quantity("force", nonnegative=True),
        "tension_max": S.Quantity("force", positive=True),
        "gravity": S.Quantity("acceleration", positive=True),
        "tension_check": S.Enum(("error", "warn"))},
        required=("towers_m", "anchors_m", "ab_offset_m", "feed_offset_m",
                  "cable_linear_density", "cable_ea", "tension_min",
                  "tension_max", "gravity", "tension_check")),
    "masses": S.List(_PART, min_items=1, description="everything the cables carry"),
    "pose_distribution": S.Map({"rule": S.Enum(("fraction", "optimal")),
                                "fraction": S.Number(minimum=0.0, maximum=1.0),
                                "soft_min_width": S.Quantity("force", positive=True)},
                               required=("rule", "fraction")),
    "cabin": _mech("max_tilt"),
    "ab_rotator": S.Map(_ab.fields, required=("alpha",) + _ab.required),
    "multibeam": _mech("range"),
    "winch": S.Map({"payout_rate": S.Quantity("speed", positive=True),
                    "payout_acceleration": S.Quantity("acceleration", positive=True),
                    "tension_rate": S.Quantity("force_rate", positive=True),
                    "power": S.Quantity("power", positive=True)},
                   required=("payout_rate", "payout_acceleration", "tension_rate", "power")),
    "feed_limits": S.Map({k: _axis() for k in SEGMENT_LIMIT_KINDS},
                         required=SEGMENT_LIMIT_KINDS),
    "defaults": S.Map({"rate": S.Quantity("frequency", positive=True, minimum=RATE_HZ[0],
                                          maximum=RATE_HZ[1], period=True),
                       "atmosphere": ATMOSPHERE_KEYS,
                       "wavelength": S.Quantity("length", positive=True),
                       "iers_table": S.String(description="finals2000A file for UT1-UTC and "
                                              "polar motion, relative to the config file")},
                      required=("rate", "atmosphere", "wavelength")),
    "park_m": S.Vector(3),
    "receiver": _RECEIVER,
    "resources": S.Map({"max_samples": S.Number(integer=True, minimum=1)},
                       required=("max_samples",)),
    "vibration": VIBRATION_SPEC,
    "profile_shape": S.Enum(PROFILE_SHAPES, description=(
        "the motion profiles' shape: optimal (time-optimal, the default) or paper (one "
        "triangular acceleration pulse per velocity change, Yao et al. 2020 Eq. 17)")),
}, required=("version", "name", "site", "reflector", "cable_robot", "masses",
             "feed_orientation", "pose_distribution", "cabin", "ab_rotator", "multibeam",
             "winch", "feed_limits", "defaults", "park_m", "receiver", "resources"),
    extra_check=_orientation_check)


def pose_rule(config: Config):
    """The pose distribution of a config: ``fraction`` (cabin tilt = k x feed tilt) or
    ``optimal`` (the tension-optimal cabin tilt fitted over the focal cap), built once and
    then read from the cache (:mod:`.rule_cache`)."""
    from ..mechanisms import pose
    if config.pose_rule == "fraction":
        return pose.FractionRule(config.geometry.cabin_fraction)
    from .rule_cache import optimal_rule
    return optimal_rule(config, build_optimal)[0]


def build_optimal(config: Config):
    """Build ``rule: optimal`` for a config (a few seconds, deterministic; :func:`pose_rule`
    caches it)."""
    from ..mechanisms import pose, statics
    return pose.build_optimal_rule(
        config.geometry, config.masses,
        statics.Rope(config.cable_linear_density, config.cable_ea), config.tension_min,
        config.tension_max, radius=config.focal_surface_radius,
        max_za=config.max_zenith_angle, width=config.soft_min_width, max_tilt=config.cabin.range,
        g=config.gravity, check_tensions=config.tension_check == "error")


def _limits(d) -> AxisLimits:
    return AxisLimits(d["speed"].si, d["acceleration"].si, d["jerk"].si)


def _mech_limits(d, key) -> MechanismLimits:
    return MechanismLimits(d[key].si, AxisLimits(d["rate"].si, d["acceleration"].si,
                                                 d["jerk"].si))


def _aperture(reflector: dict, file: str) -> float | None:
    if "aperture" not in reflector:
        return None
    a, radius = reflector["aperture"].si, reflector["radius"].si
    if a > 2 * radius:
        raise RequestError([Problem(file, 0, 0, "reflector.aperture", f"{a:g} m is wider than "
                                    f"the sphere ({2 * radius:g} m across); give at most "
                                    f"{2 * radius:g} m")])
    return a


def _orientation(v) -> FeedOrientation:
    if v["feed_orientation"] == "radial":
        return FeedOrientation()
    rows = v["back_illumination_deg"]
    return FeedOrientation("back_illumination", tuple(math.radians(r[0]) for r in rows),
                           tuple(math.radians(r[1]) for r in rows))


# Towers closer than this to one another, or anchors all closer than this to their centre, are
# a collapsed cable robot (FAST's towers are 300 m apart, its anchors 6.5 m from the centre).
MIN_SPREAD_M = 0.5


def _check_geometry(towers: np.ndarray, anchors: np.ndarray, file: str) -> None:
    """Refuse a collapsed cable robot (coincident towers, anchors all at one point), which
    the statics cannot solve."""
    problems = []
    d = np.linalg.norm(towers[:, None, :] - towers[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d < MIN_SPREAD_M, 1))
    if i.size:
        problems.append(Problem(file, 0, 0, "cable_robot.towers_m", f"towers {i[0] + 1} and "
                                f"{j[0] + 1} are {d[i[0], j[0]]:.3g} m apart; six distinct "
                                "towers are needed (FAST's are 300 m apart)"))
    spread = np.linalg.norm(anchors - anchors.mean(axis=0), axis=1).max()
    if spread < MIN_SPREAD_M:
        problems.append(Problem(file, 0, 0, "cable_robot.anchors_m", f"the cabin anchors lie "
                                f"within {spread:.3g} m of their centre; they must span the "
                                "cabin (FAST's are 6.5 m from it)"))
    if problems:
        raise RequestError(problems)


def _receiver(d) -> Receiver:
    spacing = d["beam_spacing"].si
    offsets = np.array([d["beams"][k] for k in BEAM_NAMES], dtype=float) * spacing
    return Receiver(BEAM_NAMES, offsets, spacing, d["half_power_width"].si)


def config_from_bytes(data: bytes, file: str, source: str) -> Config:
    from ..units import period_ns
    node = load_nodes(data, file)
    v, problems = S.run(CONFIG_SPEC, node, file)
    if problems:
        raise RequestError(problems)
    cr = v["cable_robot"]
    _check_geometry(np.array(cr["towers_m"], dtype=float), np.array(cr["anchors_m"], float),
                    file)
    period = period_ns(v["defaults"]["rate"])
    geometry = Geometry(
        towers=np.array(cr["towers_m"], dtype=float), anchors=np.array(cr["anchors_m"], float),
        ab_offset=np.array(cr["ab_offset_m"], float),
        feed_offset=np.array(cr["feed_offset_m"], float),
        ab_alpha=v["ab_rotator"]["alpha"].si,
        cabin_fraction=float(v["pose_distribution"]["fraction"]),
        orientation=_orientation(v))
    masses = MassModel(tuple(Part(d["name"], d["mass"].si, tuple(d["position_m"]), d["frame"])
                             for d in v["masses"]), tuple(cr["ab_offset_m"]))
    atm = v["defaults"]["atmosphere"]
    rate = v["defaults"]["rate"]
    return Config(
        name=v["name"], longitude=v["site"]["longitude"].si, latitude=v["site"]["latitude"].si,
        height=v["site"]["height"].si, reflector_radius=v["reflector"]["radius"].si,
        reflector_aperture=_aperture(v["reflector"], file),
        focal_surface_radius=v["reflector"]["focal_surface_radius"].si,
        max_zenith_angle=v["reflector"]["max_zenith_angle"].si,
        full_gain_zenith_angle=v["reflector"]["full_gain_zenith_angle"].si, geometry=geometry,
        cabin_mass=masses.total, masses=masses,
        cable_linear_density=cr["cable_linear_density"].si, cable_ea=cr["cable_ea"].si,
        tension_min=cr["tension_min"].si, tension_max=cr["tension_max"].si,
        gravity=cr["gravity"].si, tension_check=cr["tension_check"],
        pose_rule=v["pose_distribution"]["rule"],
        soft_min_width=(v["pose_distribution"]["soft_min_width"].si
                        if "soft_min_width" in v["pose_distribution"] else 20e3),
        cabin=_mech_limits(v["cabin"], "max_tilt"),
        ab_rotator=_mech_limits(v["ab_rotator"], "range"),
        multibeam=_mech_limits(v["multibeam"], "range"),
        winch=WinchLimits(*(v["winch"][k].si for k in ("payout_rate", "payout_acceleration",
                                                       "tension_rate", "power"))),
        feed_limits={k: _limits(v["feed_limits"][k]) for k in SEGMENT_LIMIT_KINDS},
        rate_hz_text=f"{float(rate.number):g} {rate.unit}", period_ns=period,
        atmosphere=Atmosphere(atm["pressure"].si, atm["temperature"].si,
                              float(atm["humidity"])),
        wavelength=v["defaults"]["wavelength"].si,
        iers_table=(str((Path(file).parent / v["defaults"]["iers_table"]))
                    if "iers_table" in v["defaults"] else None),
        park=np.array(v["park_m"], dtype=float), receiver=_receiver(v["receiver"]),
        max_samples=int(v["resources"]["max_samples"]),
        source=source, raw=data, vibration=vibration_from(v.get("vibration", "off")),
        profile_shape=v.get("profile_shape", "optimal"))


def vibration_from(value) -> Vibration | None:
    """The parsed ``vibration`` section (``off`` or the mapping) as a :class:`Vibration`."""
    if value == "off":
        return None
    lo, hi = value["band"]
    return Vibration((lo.si, hi.si), float(value["damping_ratio"]), value["max_residual"].si)


def bundled_root():
    """The bundled configs: in a source checkout (editable install, or ``python -m pytest``
    from the repository root without installing), the top-level ``configs/`` beside the
    package, so that a checkout never reads another installation's configs; when installed
    from a wheel, the package data ``fastplan_cli.configs``."""
    source = Path(__file__).resolve().parents[2] / "configs"
    if (source / "fast.yaml").is_file() and (source.parent / "pyproject.toml").is_file():
        return source
    return importlib.resources.files("fastplan_cli.configs")


def bundled_config_bytes(name: str) -> bytes:
    return bundled_root().joinpath(f"{name}.yaml").read_bytes()


def load_config(ref: str, base_dir: Path | None = None) -> Config:
    """A bundled config by name (``fast``) or a path (relative to ``base_dir``, the request's
    directory, when given)."""
    if ref in BUNDLED:
        return config_from_bytes(bundled_config_bytes(ref), f"<bundled {ref}.yaml>", ref)
    path = Path(ref)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    from .. import files
    from .loader import MAX_FILE_BYTES
    try:
        data = files.read_regular(path, MAX_FILE_BYTES, "a config")
    except files.Unreadable as exc:
        raise RequestError([Problem(str(path), 0, 0, "", f"cannot read config: "
                                    f"{exc}; name a bundled config "
                                    f"({', '.join(BUNDLED)}) or an existing file")]) from None
    return config_from_bytes(data, str(path), str(path))
