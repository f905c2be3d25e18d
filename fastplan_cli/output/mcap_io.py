"""The MCAP output contract, version 1 (docs/output-format.md): schemas, the setpoint
messages (encoded column by column, :mod:`.encoding`), and an atomic, deterministic writer.

One of the three edges that touch files. Messages are JSON (``message_encoding: json``), each
topic with a JSON Schema whose descriptions give units.
"""

from __future__ import annotations

import io
import json
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from .. import __version__
from .encoding import Message
from ..plan.timeline import SEGMENT_KINDS

FORMAT_VERSION = 1
LIBRARY = f"fastplan {__version__}"
CHUNK_SIZE = 1 << 20

_VEC = {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"},
                                         "z": {"type": "number"}},
        "required": ["x", "y", "z"], "additionalProperties": False}


def _vec(desc):
    return {**_VEC, "description": desc}


def _num(desc, nullable=False):
    return {"type": ["number", "null"] if nullable else "number", "description": desc}


def _six(desc, nullable=False):
    arr = {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6,
           "description": desc}
    return {"oneOf": [arr, {"type": "null"}], "description": desc} if nullable else arr


def _degrees(*fields, unit="deg", nullable=False) -> dict:
    """Schema of the fields restating radian ``fields`` in degrees (``NAME_deg``,
    ``NAME_deg_per_s``, ``NAME_deg_per_s2``), see :data:`.encoding.DEGREE_DIGITS`."""
    suffix = {"deg": "_deg", "deg/s": "_deg_per_s", "deg/s^2": "_deg_per_s2"}[unit]
    tail = " (null where it is null)" if nullable else ""
    return {f + suffix: _num(f"{f} in {unit}, to 10 significant digits{tail}", nullable)
            for f in fields}


def _schema(title, props, extra_required=()):
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
            "type": "object", "properties": props,
            "required": list(props), "additionalProperties": False}


FEED_SCHEMA = _schema("fastplan.FeedSetpoint", {
    "segment": {"enum": list(SEGMENT_KINDS), "description": "kind of the segment"},
    "observation": {"type": "string", "description": "the observation observed, approached "
                                                     "or left"},
    "position": _vec("feed phase centre, site frame (origin sphere centre, x east, y north, "
                     "z up), m"),
    "velocity": _vec("m/s"), "acceleration": _vec("m/s^2"), "jerk": _vec("m/s^3"),
    "speed": _num("magnitude of the velocity, m/s"),
    "acceleration_magnitude": _num("magnitude of the acceleration, m/s^2"),
    "jerk_magnitude": _num("magnitude of the jerk, m/s^3"),
    "speed_limit": _num("the config's speed limit for this segment kind, m/s"),
    "acceleration_limit": _num("the config's acceleration limit for this segment kind, m/s^2"),
    "jerk_limit": _num("the config's jerk limit for this segment kind, m/s^3"),
    "axis": _vec("unit vector of the feed's z axis, site frame: the pointing -position/|position| "
                 "leaned towards the vertical by illumination_angle (back-illumination)"),
    "illumination_angle": _num("back-illumination angle: the feed's axis from the pointing, "
                               "towards the vertical, rad (0 with feed_orientation: radial and "
                               "below the full-gain zenith angle)"),
    "tilt_azimuth": _num("tilt-and-torsion phi of the feed frame R_C R_AB, rad, from +x "
                         "towards +y (0 at zero tilt, where it is undefined)"),
    "tilt": _num("tilt of the feed axis from +z, rad"),
    "torsion": _num("torsion of the feed frame R_C R_AB (before the multibeam rotation), rad"),
    "zenith_angle": _num("zenith angle of the pointing (-position/|position|), rad"),
    "ra": _num("ICRS right ascension of the beam centre on observing segments, at the epoch "
               "of observation (proper motion applied), rad", True),
    "dec": _num("ICRS declination of the beam centre on observing segments, at the epoch of "
                "observation (proper motion applied), rad", True),
    **_degrees("illumination_angle", "tilt_azimuth", "tilt", "torsion", "zenith_angle"),
    **_degrees("ra", "dec", nullable=True),
})

CABLE_SCHEMA = _schema("fastplan.CableRobotSetpoint", {
    "control_point": _vec("A-B rotator centre P_AB (Eq. 9), site frame, m"),
    "cabin_center": _vec("centre of the cabin's cable-anchor plane, site frame, m"),
    "cabin_tilt_azimuth": _num("tilt azimuth of the cabin R_C, rad (0 at zero tilt)"),
    "cabin_tilt": _num("tilt of the cabin R_C, rad (torsion is 0)"),
    "cabin_angular_rate": _num("magnitude of the cabin's angular velocity, rad/s"),
    "cabin_angular_accel": _num("magnitude of the cabin's angular acceleration, rad/s^2"),
    "cable_lengths": _six("straight chord lengths tower exit -> cabin anchor, config cable "
                          "order, m"),
    "cable_rates": _six("time derivatives of the chord lengths, m/s"),
    "cable_accels": _six("second time derivatives of the chord lengths, m/s^2"),
    "cable_tensions": _six("cable tensions at the cabin end (elastic catenary), N"),
    "tower_tensions": _six("cable tensions at the tower exit points, N"),
    "cable_unstrained_lengths": _six("unstrained rope length from tower exit point to cabin "
                                     "anchor: what the winches pay out, m"),
    "cable_payout_rates": _six("time derivatives of the unstrained lengths: the winches' "
                               "payout rates (+: paying out), m/s"),
    "cable_payout_accels": _six("second time derivatives of the unstrained lengths, m/s^2"),
    "cable_sags": _six("largest vertical distance between chord and rope, m"),
    **_degrees("cabin_tilt_azimuth", "cabin_tilt"),
    **_degrees("cabin_angular_rate", unit="deg/s"),
    **_degrees("cabin_angular_accel", unit="deg/s^2"),
})

AB_SCHEMA = _schema("fastplan.ABRotatorSetpoint", {
    "theta_a": _num("A axis angle, rad"), "theta_b": _num("B axis angle, rad"),
    "rate_a": _num("rad/s"), "rate_b": _num("rad/s"),
    "accel_a": _num("rad/s^2"), "accel_b": _num("rad/s^2"),
    **_degrees("theta_a", "theta_b"), **_degrees("rate_a", "rate_b", unit="deg/s"),
    **_degrees("accel_a", "accel_b", unit="deg/s^2"),
})

MULTIBEAM_SCHEMA = _schema("fastplan.MultibeamSetpoint", {
    "angle": _num("rotation of the multibeam receiver about the feed's z axis, rad"),
    "rate": _num("rad/s"), "accel": _num("rad/s^2"),
    **_degrees("angle"), **_degrees("rate", unit="deg/s"),
    **_degrees("accel", unit="deg/s^2"),
})

SEGMENT_SCHEMA = _schema("fastplan.Segment", {
    "kind": {"enum": list(SEGMENT_KINDS)},
    "observation": {"type": "string"},
    "label": {"type": ["string", "null"], "description": "e.g. on/off, or null"},
    "row": {"type": ["integer", "null"], "description": "0-based scan row, or null"},
    "start_ns": {"type": "integer", "description": "start, ns since the Unix epoch (UTC)"},
    "end_ns": {"type": "integer", "description": "end (exclusive), ns since the Unix epoch"},
    "duration_s": {"type": "number", "description": "s"},
    "start_time": {"type": "object", "description": "start_ns as Foxglove's time, exact in "
                   "JavaScript (start_ns is above 2^53)",
                   "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
    "end_time": {"type": "object", "description": "end_ns as Foxglove's time",
                 "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
})

VIBRATION_TOPIC = "/vibration"
VIBRATION_SCHEMA = _schema("fastplan.Vibration", {
    "residual": _num("modelled residual oscillation of the cabin on its cables: the largest, "
                     "over the configured band of suspension modes, of the amplitude the "
                     "oscillation would keep if nothing accelerated the cabin from now on, m"),
    "limit": _num("vibration.max_residual, which applies while observing, m"),
})

BEAMS_TOPIC = "/beams"
BEAMS_SCHEMA = _schema("fastplan.Beams", {
    "observation": {"type": "string", "description": "the observation observed, approached "
                                                     "or left"},
    "segment": {"enum": list(SEGMENT_KINDS), "description": "kind of the segment"},
    "beams": {"type": "array", "description": "the receiver's beams, M01 (the beam centre) "
                                              "first",
              "items": {"type": "object", "properties": {
                  "name": {"type": "string", "description": "beam name, e.g. M01"},
                  "ra": _num("ICRS right ascension the beam points at, rad"),
                  "dec": _num("ICRS declination the beam points at, rad")},
                  "required": ["name", "ra", "dec"], "additionalProperties": False}},
})

TOPICS = {
    "/feed": FEED_SCHEMA,
    "/cable_robot": CABLE_SCHEMA,
    "/ab_rotator": AB_SCHEMA,
    "/multibeam": MULTIBEAM_SCHEMA,
    "/segments": SEGMENT_SCHEMA,
}
SETPOINT_TOPICS = ("/feed", "/cable_robot", "/ab_rotator", "/multibeam")


# --------------------------------------------------------------------------------------------
# Bulk encoding
#
# orjson formats a whole column at once with a shortest round-trip algorithm, handed the
# column as Python floats: about 0.12 us a number here, against 0.5-0.7 us for Python's repr
# or '%.17g'. Not through orjson's numpy serialiser (OPT_SERIALIZE_NUMPY, 0.03 us a number
# faster): in orjson 3.12.0 and 3.13.0 it overruns its buffer on long columns of long numbers
# (a heap corruption that aborts the process or can alter the text); its float writer on
# Python floats writes the same bytes and is sound in every release tested
# (docs/design.md, Dependencies).


# --------------------------------------------------------------------------------------------
# Writing


@dataclass(frozen=True)
class Attachment:
    """A file stored in the plan (the request, the resolved config)."""

    name: str
    media_type: str
    data: bytes


class PlanWriter:
    """Writes one plan. Use as a context manager over a temporary file; see :func:`atomic`."""

    def __init__(self, stream, compression: str = "zstd", chunk_size: int = CHUNK_SIZE):
        from mcap.writer import CompressionType, Writer
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}[compression]
        self._w = Writer(stream, chunk_size=chunk_size, compression=comp, enable_data_crcs=True)
        self._w.start(profile="", library=LIBRARY)
        self.channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._schemas: dict[str, int] = {}
        for topic, schema in TOPICS.items():
            self.register(topic, schema)

    def register(self, topic: str, schema: dict, name: str | None = None):
        """A channel for ``topic``; channels of the same schema share one schema record."""
        name = name or schema["title"]
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._schemas[name] = self._w.register_schema(
                name=name, encoding="jsonschema",
                data=json.dumps(schema, sort_keys=True).encode())
        self.channels[topic] = self._w.register_channel(topic=topic, message_encoding="json",
                                                        schema_id=sid)

    def _next(self, cid: int, count: int = 1) -> int:
        """The sequence number of the next message on channel ``cid`` (from 1), reserving
        ``count``."""
        first = self._sequence.get(cid, 0) + 1
        self._sequence[cid] = first + count - 1
        return first

    def write_rows(self, t_ns: np.ndarray, topics: list[tuple[str, list[bytes]]],
                   extra: Iterable[tuple[int, str, bytes]] = ()):
        """Write the messages of consecutive samples, interleaved in time order.

        ``topics``: per topic its encoded messages, one per sample of ``t_ns``. ``extra``:
        (time, topic, data) messages such as segments, written before samples at or after
        their time. Each channel numbers its messages 1, 2, ... (``sequence``)."""
        add = self._w.add_message
        times = t_ns.tolist()
        chans = [(self.channels[name], msgs) for name, msgs in topics]
        chans = [(cid, msgs, self._next(cid, len(times)) - 1) for cid, msgs in chans]
        pending = sorted(extra, key=lambda e: e[0])

        def add_extra(te, topic, data):
            cid = self.channels[topic]
            add(cid, te, data, te, self._next(cid))

        k = 0
        for i, t in enumerate(times):
            while k < len(pending) and pending[k][0] <= t:
                add_extra(*pending[k])
                k += 1
            for cid, msgs, base in chans:
                add(cid, t, msgs[i], t, base + i + 1)
        for e in pending[k:]:
            add_extra(*e)

    def finish(self, metadata: dict[str, str], attachments: list[Attachment], time_ns: int):
        for a in attachments:
            self._w.add_attachment(create_time=time_ns, log_time=time_ns, name=a.name,
                                   media_type=a.media_type, data=a.data)
        self._w.add_metadata("fastplan", metadata)
        self._w.finish()


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove temporary files of ``path`` left by writers that died (``SIGKILL``, power loss):
    ``.NAME.PID.XXXX.tmp`` in the target's directory whose PID is not a live process on this
    host. Files of live writers (a parallel batch worker, say) are kept. Returns those removed."""
    from ..processes import alive
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    prefix = f".{path.name}."
    removed = []
    try:
        names = os.listdir(directory)
    except OSError:
        return removed
    for name in sorted(names):
        if not (name.startswith(prefix) and name.endswith(".tmp")):
            continue
        pid, _, rest = name[len(prefix):-len(".tmp")].partition(".")
        if not (pid.isdigit() and rest) or int(pid) == os.getpid() or alive(int(pid)):
            continue
        try:
            os.unlink(directory / name)
            removed.append(directory / name)
        except OSError:
            pass
    return removed


def check_target(path, inputs=()) -> None:
    """Refuse an output ``path`` that names one of the ``inputs`` (the request itself, say),
    an existing FIFO, device or directory, or lies in a missing directory (UsageError, exit 2).
    ``-`` (standard output) is refused when it is a terminal."""
    import stat

    from ..errors import UsageError
    from ..files import display
    if str(path) == "-":
        if sys.stdout.isatty():
            raise UsageError("-o -: standard output is a terminal; redirect it to a file or "
                             "a pipe to receive the MCAP bytes")
        return
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise UsageError(f"{display(path)}: cannot write there: {exc.strerror}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if \
                stat.S_ISFIFO(st.st_mode) else "a device or other special file"
            raise UsageError(f"{display(path)}: is {kind}; -o names a regular file to write "
                             "(or - for standard output)")
        for other in inputs:
            if other is not None and str(other) != "-" and os.path.exists(other) and \
                    os.path.samefile(other, path):
                raise UsageError(f"{display(path)}: -o names an input ({display(other)}); "
                                 "write the plan to another file")
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"{display(directory)}: no such directory (for {display(path)}); "
                         "create it or write elsewhere")


class atomic:
    """Write ``path`` atomically: a temporary file ``.NAME.PID.XXXX.tmp`` in the same directory,
    renamed over the target only when complete (``os.replace``); on any error the temporary file
    is removed and the target is untouched. A killed writer cannot remove its temporary file;
    the next write of the same target removes those whose PID is dead
    (:func:`remove_stale_temporaries`), so they do not pile up."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.tmp: Path | None = None
        self.stream = None
        self.removed: list[Path] = []

    def __enter__(self):
        from ..errors import UsageError
        from ..files import display
        directory = self.path.parent if str(self.path.parent) else Path(".")
        self.removed = remove_stale_temporaries(self.path)
        try:
            fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.{os.getpid()}.",
                                        suffix=".tmp", dir=directory)
        except OSError as exc:
            raise UsageError(f"{display(directory)}: cannot write {self.path.name} there: "
                             f"{exc.strerror}") from None
        self.tmp = Path(name)
        self.stream = os.fdopen(fd, "wb")
        return self.stream

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self.stream.flush()
                os.fsync(self.stream.fileno())
            self.stream.close()
            if exc_type is None:
                os.chmod(self.tmp, 0o644)
                os.replace(self.tmp, self.path)
                self.tmp = None
        except OSError as err:
            if not err.filename:          # disk full on flush: name the file being written
                err.filename = str(self.path)
            raise
        finally:
            if self.tmp is not None and self.tmp.exists():
                self.tmp.unlink()
        if isinstance(exc, OSError) and not exc.filename:
            exc.filename = str(self.path)
        return False


class to_stdout:
    """Write to standard output: into an unnamed temporary file, copied out only when
    complete (so a failed plan writes nothing)."""

    def __enter__(self):
        self.stream = tempfile.TemporaryFile()
        return self.stream

    def __exit__(self, exc_type, exc, tb):
        import shutil
        try:
            if exc_type is None:
                self.stream.seek(0)
                out = sys.stdout.buffer
                shutil.copyfileobj(self.stream, out, 1 << 20)
                out.flush()
        finally:
            self.stream.close()
        return False


# --------------------------------------------------------------------------------------------
# The plan's topics


def encode_setpoints(sp) -> list[tuple[str, list[bytes]]]:
    """Encode a :class:`~fastplan_cli.plan.planner.Setpoints` chunk into the setpoint topics,
    each as soon as its columns are made: a column is a list of small bytes objects, and the
    four topics' columns at once would take 80 MB for 10 000 samples."""
    n = sp.t_ns.size
    norm = np.linalg.norm
    feed = (Message(n).strings("segment", sp.segment).strings("observation", sp.observation)
            .vector("position", sp.p).vector("velocity", sp.v).vector("acceleration", sp.a)
            .vector("jerk", sp.j).number("speed", norm(sp.v, axis=1))
            .number("acceleration_magnitude", norm(sp.a, axis=1))
            .number("jerk_magnitude", norm(sp.j, axis=1))
            .number("speed_limit", sp.feed_limit[:, 0])
            .number("acceleration_limit", sp.feed_limit[:, 1])
            .number("jerk_limit", sp.feed_limit[:, 2])
            .vector("axis", sp.axis)
            .number("illumination_angle", sp.illumination_angle)
            .number("tilt_azimuth", sp.tilt_azimuth)
            .number("tilt", sp.tilt).number("torsion", sp.torsion)
            .number("zenith_angle", sp.zenith_angle).number("ra", sp.ra, nullable=True)
            .number("dec", sp.dec, nullable=True)
            .degrees("illumination_angle_deg", sp.illumination_angle)
            .degrees("tilt_azimuth_deg", sp.tilt_azimuth).degrees("tilt_deg", sp.tilt)
            .degrees("torsion_deg", sp.torsion).degrees("zenith_angle_deg", sp.zenith_angle)
            .degrees("ra_deg", sp.ra, nullable=True).degrees("dec_deg", sp.dec, nullable=True)
            ).encode()
    cable = (Message(n).vector("control_point", sp.control_point)
             .vector("cabin_center", sp.cabin_center)
             .number("cabin_tilt_azimuth", sp.cabin_tilt_azimuth)
             .number("cabin_tilt", sp.cabin_tilt)
             .number("cabin_angular_rate", sp.cabin_omega[:, 0])
             .number("cabin_angular_accel", sp.cabin_omega[:, 1])
             .array("cable_lengths", sp.cable[0])
             .array("cable_rates", sp.cable[1]).array("cable_accels", sp.cable[2])
             .array("cable_tensions", sp.tensions).array("tower_tensions", sp.tower_tensions)
             .array("cable_unstrained_lengths", sp.unstrained)
             .array("cable_payout_rates", sp.winch.payout_rate)
             .array("cable_payout_accels", sp.winch.payout_accel)
             .array("cable_sags", sp.sags)
             .degrees("cabin_tilt_azimuth_deg", sp.cabin_tilt_azimuth)
             .degrees("cabin_tilt_deg", sp.cabin_tilt)
             .degrees("cabin_angular_rate_deg_per_s", sp.cabin_omega[:, 0])
             .degrees("cabin_angular_accel_deg_per_s2", sp.cabin_omega[:, 1])).encode()
    ab = (Message(n).number("theta_a", sp.ab[0, :, 0]).number("theta_b", sp.ab[0, :, 1])
          .number("rate_a", sp.ab[1, :, 0]).number("rate_b", sp.ab[1, :, 1])
          .number("accel_a", sp.ab[2, :, 0]).number("accel_b", sp.ab[2, :, 1])
          .degrees("theta_a_deg", sp.ab[0, :, 0]).degrees("theta_b_deg", sp.ab[0, :, 1])
          .degrees("rate_a_deg_per_s", sp.ab[1, :, 0])
          .degrees("rate_b_deg_per_s", sp.ab[1, :, 1])
          .degrees("accel_a_deg_per_s2", sp.ab[2, :, 0])
          .degrees("accel_b_deg_per_s2", sp.ab[2, :, 1])).encode()
    mb = (Message(n).number("angle", sp.multibeam[0]).number("rate", sp.multibeam[1])
          .number("accel", sp.multibeam[2]).degrees("angle_deg", sp.multibeam[0])
          .degrees("rate_deg_per_s", sp.multibeam[1])
          .degrees("accel_deg_per_s2", sp.multibeam[2])).encode()
    return [("/feed", feed), ("/cable_robot", cable), ("/ab_rotator", ab), ("/multibeam", mb)]


def encode_segment(seg) -> bytes:
    from .foxglove import stamp
    return json.dumps({"kind": seg.kind, "observation": seg.observation, "label": seg.label,
                       "row": seg.row, "start_ns": seg.start_ns, "end_ns": seg.end_ns,
                       "duration_s": seg.duration_s, "start_time": stamp(seg.start_ns),
                       "end_time": stamp(seg.end_ns)}, separators=(",", ":")).encode()


TF_PERIOD_NS = 1_000_000_000   # /tf and /scene at 1 Hz (or every sample at slower rates)


def _every(t_ns: np.ndarray, period_ns: int, ends=()) -> np.ndarray:
    """Indices of the samples on whole multiples of ``period_ns`` (every sample if the
    setpoint period is longer) and of those at the instants ``ends`` (the plan's first and
    last, so that a viewer has frames from the first instant to the last)."""
    if t_ns.size > 1 and int(t_ns[1] - t_ns[0]) >= period_ns:
        return np.arange(t_ns.size)
    keep = t_ns % period_ns == 0
    for e in ends:
        keep |= t_ns == e
    return np.nonzero(keep)[0]


def vibration_messages(sp) -> list[tuple[int, str, bytes]]:
    """``/vibration`` messages for a chunk of setpoints (at the /tf rate)."""
    i = _every(sp.t_ns, TF_PERIOD_NS)
    if sp.residual is None or not i.size:
        return []
    msgs = Message(i.size).number("residual", sp.residual[i]) \
        .number("limit", np.full(i.size, sp.max_residual)).encode()
    return list(zip(sp.t_ns[i].tolist(), [VIBRATION_TOPIC] * i.size, msgs))


def _slice_catenary(cat, idx):
    from dataclasses import fields, replace
    return replace(cat, **{f.name: getattr(cat, f.name)[idx] for f in fields(cat)
                           if np.ndim(getattr(cat, f.name)) >= 1})


def encode_beams(sp, i: np.ndarray, beams) -> list[bytes]:
    """``/beams`` messages at the samples ``i`` of a setpoint chunk: each beam's ICRS position
    from the feed pose and multibeam angle (``beams``: a :class:`~fastplan_cli.sky.beams.BeamSky`)."""
    ra, dec = beams.radec(sp.t_ns[i], sp.p[i], sp.cabin_rotation[i] @ sp.ab_rotation[i],
                          sp.multibeam[0][i], [sp.observation[k] for k in i.tolist()])
    return (Message(i.size).strings("observation", [sp.observation[k] for k in i.tolist()])
            .strings("segment", [sp.segment[k] for k in i.tolist()])
            .objects("beams", beams.receiver.names, {"ra": ra, "dec": dec}).encode())


def frame_messages(sp, geometry, scene: bool, ends=(), beams=None
                   ) -> list[tuple[int, str, bytes]]:
    """``/tf`` and ``/beams`` (and with ``scene`` the cables on ``/scene``) for a chunk of
    setpoints, at the :data:`TF_PERIOD_NS` instants and at ``ends``."""
    from . import foxglove
    out = []
    i = _every(sp.t_ns, TF_PERIOD_NS, ends)
    if i.size:
        msgs = foxglove.encode_tf(sp.t_ns[i], sp.cabin_center[i], sp.cabin_rotation[i],
                                  geometry.ab_offset, sp.ab_rotation[i], geometry.feed_offset,
                                  sp.multibeam[0][i])
        out += foxglove.tf_messages(sp.t_ns[i], msgs)
        if beams is not None:
            out += list(zip(sp.t_ns[i].tolist(), [BEAMS_TOPIC] * i.size,
                            encode_beams(sp, i, beams)))
        if scene:
            msgs = foxglove.encode_cables(sp.t_ns[i], sp.anchor_points[i], geometry.towers,
                                          _slice_catenary(sp.catenary, i))
            out += list(zip(sp.t_ns[i].tolist(), [foxglove.SCENE_TOPIC] * i.size, msgs))
    return out


def _timed(plan, metadata: dict, drawing) -> list[tuple[int, str, bytes]]:
    """The messages known before any setpoint, in time order: ``/segments``, the ``/log`` of
    each segment's start (and of an Earth-orientation warning), and with ``drawing`` the
    ``/telescope`` and ``/feed_path`` pictures at the plan's first sample."""
    from . import foxglove
    out = [(s.start_ns, "/segments", encode_segment(s)) for s in plan.segments]
    out += [(s.start_ns, foxglove.LOG_TOPIC, foxglove.encode_log(
        s.start_ns, foxglove.INFO, "timeline", foxglove.segment_text(s))) for s in plan.segments]
    eop = metadata.get("eop_source", "")
    if "WARNING" in eop:
        out.append((plan.start_ns, foxglove.LOG_TOPIC, foxglove.encode_log(
            plan.start_ns, foxglove.WARNING, "earth orientation", eop)))
    if drawing is not None:
        first = plan.grid()[0]
        out += [(first, foxglove.TELESCOPE_TOPIC, foxglove.encode_telescope(first, drawing)),
                (first, foxglove.FEED_PATH_TOPIC,
                 foxglove.encode_feed_path(first, plan.segments))]
    return sorted(out, key=lambda e: e[0])


def _end_log(plan, warnings: list[str]) -> tuple[int, str, bytes]:
    from . import foxglove
    from ..units import NS, utc
    first, n = plan.grid()
    s = round((plan.end_ns - plan.start_ns) / NS)
    said = f"{len(warnings)} warning{'s' if len(warnings) != 1 else ''}" if warnings else \
        "no warnings"
    text = (f"end of plan at {utc(plan.end_ns)}: {s // 3600}:{s // 60 % 60:02d}:{s % 60:02d} "
            f"in {len(plan.segments)} segments, {n} samples per topic, {said}")
    return plan.end_ns, foxglove.LOG_TOPIC, foxglove.encode_log(plan.end_ns, foxglove.INFO,
                                                                "timeline", text)


@dataclass(frozen=True)
class Prepared:
    """What :func:`write_plan` writes, as a value: iterating it checks and encodes each chunk
    of ``chunks()`` and yields (times, topics, messages due at its samples, the warnings so
    far). It pickles when its parts do (a plan, a config, ``functools.partial`` of a module
    function, a check object), so that the chunk process may be spawned."""

    plan: Any
    chunks: Callable[[], Iterable]
    check: Callable | None
    geometry: Any
    scene: bool
    metadata: dict
    drawing: Any = None
    beams: Any = None

    def __iter__(self):
        """A new warning is logged on ``/log`` at its instant (its ``t_ns``, else the chunk's
        first sample)."""
        from . import foxglove
        plan, check = self.plan, self.check
        timed = _timed(plan, self.metadata, self.drawing)
        first, n = plan.grid()
        ends = (first, first + (n - 1) * plan.period_ns)
        k = 0
        warnings: list = []
        for sp in self.chunks():
            seen = len(warnings)
            if check is not None:
                warnings = list(check(sp) or ())
            due = []
            for w in warnings[seen:]:
                t = getattr(w, "t_ns", int(sp.t_ns[0]))
                due.append((t, foxglove.LOG_TOPIC,
                            foxglove.encode_log(t, foxglove.WARNING, "checks", str(w))))
            last = int(sp.t_ns[-1])
            while k < len(timed) and timed[k][0] <= last:
                due.append(timed[k])
                k += 1
            if self.geometry is not None:
                due += frame_messages(sp, self.geometry, self.scene, ends, self.beams)
            due += vibration_messages(sp)
            yield sp.t_ns, encode_setpoints(sp), due, [str(w) for w in warnings]
            del sp, due          # not kept while the next chunk is computed
        warnings = [str(w) for w in warnings]
        yield np.zeros(0, dtype=np.int64), [], timed[k:] + [_end_log(plan, warnings)], warnings


class RemoteTraceback(Exception):
    """The traceback of an exception raised in the chunk process (shown with ``--debug``)."""

    def __str__(self):
        return self.args[0]


class _Frames(io.RawIOBase):
    """A pipe ``Connection`` as a stream of bytes, so that an item is pickled into it and
    unpickled out of it frame by frame (pickle's frames of 64 KiB, one message each): neither
    process holds an item pickled whole (about 33 MB for 10 000 samples), nor, on reading,
    the grown copies of it that ``recv_bytes`` of one large message makes."""

    def __init__(self, conn):
        self._conn = conn
        self._buf = memoryview(b"")

    def writable(self):
        return True

    def readable(self):
        return True

    def write(self, b) -> int:
        m = memoryview(b)    # (the pickler hands large buffers over as they are)
        self._conn.send_bytes(m)
        return m.nbytes

    def readinto(self, b) -> int:
        if not self._buf:
            self._buf = memoryview(self._conn.recv_bytes())   # EOFError: the sender ended
        k = min(len(b), len(self._buf))
        b[:k] = self._buf[:k]
        self._buf = self._buf[k:]
        return k


def _produce(conn, items: Iterable, parent_pid: int):
    """Chunk process: pickle each item into the pipe as ``("item", item)``, then ``("done",
    None)``; an exception is sent with its traceback text, and the process ends (a closed
    pipe means the writer stopped). An item has gone once the writer has read it, so the
    next one is computed while the writer writes this one, and no further ahead."""
    import pickle

    from ..processes import die_with_parent
    die_with_parent(parent_pid)
    out = _Frames(conn)
    try:
        for item in items:
            pickle.dump(("item", item), out, protocol=pickle.HIGHEST_PROTOCOL)
            del item
        payload = pickle.dumps(("done", None))
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):     # the writer stopped
            return
        payload = _error(exc)
    except BaseException as exc:   # noqa: BLE001 - handed to the writer, raised there
        payload = _error(exc)
    try:
        out.write(payload)
    except OSError:
        pass


def _error(exc: BaseException) -> bytes:
    """The pickled ``("error", (exception, traceback text))`` of the exception being
    handled (a RuntimeError naming it if it does not pickle)."""
    import pickle
    import traceback
    tb = traceback.format_exc()
    try:
        return pickle.dumps(("error", (exc, tb)))
    except Exception:          # noqa: BLE001 - an exception that does not pickle
        return pickle.dumps(("error", (RuntimeError(f"{type(exc).__name__}: {exc}"), tb)))


def _in_child(items: Iterable, start_method: str | None = None):
    """Iterate ``items`` in a second process, one step ahead of the consumer, so the next
    chunk is computed, checked and encoded on the second core while this one is written.

    The child gets ``items`` by ``fork`` (it inherits them) or, with ``start_method``
    ``"spawn"``, pickled (a :class:`Prepared` pickles); it pickles each item into a pipe
    and computes the next only once this one has been read, so memory stays bounded. The
    bytes written are the same as in one process (the parent writes every item in order). An
    exception in the child is raised here at the item where it happened, with the child's
    traceback as its cause. When the consumer stops early the pipe closes and the child ends."""
    import multiprocessing as mp
    import pickle
    ctx = mp.get_context(start_method or START_METHOD)
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_produce, args=(send, items, os.getpid()),
                       name="fastplan-chunks")
    for stream in (sys.stdout, sys.stderr):   # the child flushes what it inherits on exit
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    proc.start()
    send.close()
    pipe = io.BufferedReader(_Frames(recv), 1 << 16)
    try:
        while True:
            try:
                kind, payload = pickle.load(pipe)
            except (EOFError, pickle.UnpicklingError):
                proc.join(5.0)
                raise RuntimeError(f"the chunk process ended without a result (exit code "
                                   f"{proc.exitcode})") from None
            if kind == "item":
                yield payload
                del payload      # the writer is done with it: not kept while the next arrives
            elif kind == "error":
                exc, tb = payload
                raise exc from RemoteTraceback(tb)
            else:
                return
    finally:
        recv.close()
        proc.join(5.0)
        if proc.is_alive():
            proc.kill()
            proc.join()


# Long plans compute chunks in a second process while the first writes (:func:`_in_child`);
# below this many samples a fork costs more than it overlaps. ``fastplan batch`` with several
# workers writes with ``pipeline=False``: its workers already use every core.
PIPELINE_MIN_SAMPLES = 50_000


def _default_start_method() -> str:
    """``fork`` on Linux, where it is cheapest (the child has the plan without pickling it);
    ``spawn`` elsewhere (macOS's system libraries are not fork-safe, Windows has no fork)."""
    import multiprocessing as mp
    if sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods():
        return "fork"
    return "spawn"


START_METHOD = _default_start_method()


def write_plan(path: Path, plan, chunks: Callable[[], Iterable], metadata: dict[str, str],
               attachments: list[Attachment], check=None, geometry=None, scene: bool = False,
               drawing=None, beams=None, progress=None, pipeline: bool = True) -> list[str]:
    """Write a plan atomically and return the warnings ``check`` found (with the plan's own).
    ``chunks()`` yields setpoint chunks in time order; ``check`` is
    called on each before it is written and may raise to abandon the file; it returns the
    warnings found so far, which go to ``metadata["warnings"]`` and to ``/log``. With
    ``geometry`` the Foxglove frames go to ``/tf`` (and with ``scene`` the cables to
    ``/scene``); with ``drawing`` (a :class:`~fastplan_cli.output.foxglove.Drawing`) the
    telescope and the feed's path go to ``/telescope`` and ``/feed_path``; with ``beams`` (a
    :class:`~fastplan_cli.sky.beams.BeamSky`) the beams' ICRS positions go to ``/beams`` at the
    ``/tf`` instants.
    Long plans compute the next chunk in a second process while writing this one
    (:func:`_in_child`) unless ``pipeline`` is false. ``progress(samples written, samples)`` is called after each chunk."""
    from . import foxglove
    first, n = plan.grid()
    items: Iterable = Prepared(plan, chunks, check, geometry, scene, metadata, drawing, beams)
    if pipeline and n >= PIPELINE_MIN_SAMPLES:
        items = _in_child(items)
    with (to_stdout() if str(path) == "-" else atomic(path)) as stream:
        w = PlanWriter(stream)
        w.register(foxglove.LOG_TOPIC, foxglove.schema("Log"))
        scenes = ([foxglove.TELESCOPE_TOPIC, foxglove.FEED_PATH_TOPIC] if drawing else []) + \
            ([foxglove.SCENE_TOPIC] if geometry is not None and scene else [])
        if geometry is not None:
            w.register(foxglove.TF_TOPIC, foxglove.schema("FrameTransform"))
            if beams is not None:
                w.register(BEAMS_TOPIC, BEAMS_SCHEMA)
        if scenes:
            update = foxglove.schema("SceneUpdate")
            for topic in scenes:
                w.register(topic, update)
        if plan.vibration is not None:
            w.register(VIBRATION_TOPIC, VIBRATION_SCHEMA)
        warnings: list[str] = []
        done = 0
        for t_ns, topics, due, warnings in items:
            w.write_rows(t_ns, topics, due)
            done += int(t_ns.size)
            del topics, due      # before the next chunk arrives, not after
            if progress is not None:
                progress(done, n)
        if warnings:
            metadata = {**metadata, "warnings": "\n".join(warnings)}
        w.finish(metadata, attachments, first)
    return warnings
