"""Foxglove visualisation topics, encoded from the plan and its setpoints. Pure: the MCAP writer
registers the channels and writes the bytes.

- ``/tf`` (``foxglove.FrameTransform``): the mechanism frames.
- ``/telescope`` (``foxglove.SceneUpdate``, one message at the plan's first instant): the
  reflector, its rim, the focal cap and the towers in frame ``site``, and the cabin and the feed
  drawn in their own frames (``frame_locked``), so that they move with ``/tf``.
- ``/feed_path`` (``foxglove.SceneUpdate``, one message at the first instant): the feed's whole
  planned path, one line strip per segment, coloured by segment kind.
- ``/scene`` (``foxglove.SceneUpdate``, with ``fastplan plan --scene``): the six sagging cables
  as line strips, at the ``/tf`` instants.
- ``/log`` (``foxglove.Log``): what the plan does and what it warns about, at the instants it
  happens.

Schemas are Foxglove's as published (``foxglove_schemas/``, see its README), registered with
``schema_encoding: jsonschema`` and ``message_encoding: json`` under their titles. Each topic
that draws something static has a single message, so that a viewer that seeks anywhere in the
plan still finds it (players backfill the last message of each topic before the seek time).

Frames (docs/design.md): ``site`` (origin sphere centre, x east, y north, z up, m) ->
``cabin`` (the cable-anchor plane, ``cabin_center``, ``R_C``) -> ``ab_rotator`` (``ab_offset``
in the cabin frame, ``R_AB``) -> ``feed`` (``feed_offset`` in the rotator frame, rotated by the
multibeam angle about the feed's z axis). A FrameTransform gives the child frame's origin and
orientation in its parent, so a point maps child -> parent as ``x_parent = R x_child + t`` and
composing the three reproduces the chain:
``feed = cabin_center + R_C ab_offset + R_C R_AB feed_offset``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._arrays import unique_rows
from ..mechanisms.catenary import end_offsets
from ..mechanisms.rotations import quaternion_from_matrix
from .encoding import Message, column, json_numbers
from ..units import NS

FRAME_IDS = ("site", "cabin", "ab_rotator", "feed")
TF_TOPIC = "/tf"
TELESCOPE_TOPIC = "/telescope"
FEED_PATH_TOPIC = "/feed_path"
SCENE_TOPIC = "/scene"
LOG_TOPIC = "/log"

# Points along each drawn cable: 16 chords of about 19 m keep the drawn rope within a few cm of
# the catenary (its sag is about 8 m).
CABLE_POINTS = 17
# The feed's path is drawn through the segment boundaries and points this far apart.
PATH_STEP_NS = 10_000_000_000
# Coordinates of drawings are rounded to this many decimals of a metre (1 mm): a picture, not
# a setpoint, and half the bytes.
DRAWING_DECIMALS = 3

# Sizes that only shape the picture (m): no mechanism depends on them.
TOWER_DIAMETER = 4.0
CABIN_THICKNESS = 2.0
HORN_DIAMETER = 1.5
FEED_AXIS_LENGTH = 8.0

# Foxglove log levels (foxglove.LogLevel).
INFO, WARNING = 2, 3


def schema(name: str) -> dict:
    """Foxglove's published JSON schema ``foxglove.NAME`` (``FrameTransform``, ``SceneUpdate``,
    ``Log``), as shipped in ``foxglove_schemas/``."""
    import importlib.resources
    import json
    return json.loads(importlib.resources.files(__package__).joinpath(
        "foxglove_schemas", f"{name}.json").read_bytes())


# ---------------------------------------------------------------------------------------------
# Encoding helpers


def _integers(values) -> list[bytes]:
    v = np.ascontiguousarray(values, dtype=np.int64)
    if v.size == 0:
        return []
    return json_numbers(v)[1:-1].split(b",")


def split_time(t_ns) -> tuple[np.ndarray, np.ndarray]:
    """``(sec, nsec)`` (int64) of integer nanoseconds since the Unix epoch (>= 0)."""
    t = np.asarray(t_ns, dtype=np.int64)
    if np.any(t < 0):
        raise ValueError("Foxglove times are unsigned: instants before 1970 cannot be written")
    return t // NS, t % NS


def stamp(t_ns: int) -> dict:
    """Foxglove's time ``{sec, nsec}`` of integer nanoseconds since the Unix epoch."""
    sec, nsec = split_time(int(t_ns))
    return {"sec": int(sec), "nsec": int(nsec)}


class _FrameMessage(Message):
    """:class:`~fastplan_cli.output.encoding.Message` with Foxglove's time and quaternion objects."""

    def time(self, name: str, t_ns):
        sec, nsec = split_time(t_ns)
        self.template.append(self._key(name) + b'{"sec":%s,"nsec":%s}')
        self.columns += [_integers(sec), _integers(nsec)]
        return self

    def quaternion(self, name: str, R: np.ndarray):
        q = quaternion_from_matrix(R)
        self.template.append(self._key(name) + b'{"x":%s,"y":%s,"z":%s,"w":%s}')
        self.columns += [column(q[:, k]) for k in range(4)]
        return self


def _rows3(x, n) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (n, 3))


def _rz(angle) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(np.shape(angle) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


# ---------------------------------------------------------------------------------------------
# /tf


def encode_tf(t_ns, cabin_center, R_C, ab_offset, R_AB, feed_offset,
              multibeam_angle) -> list[bytes]:
    """``/tf`` messages (``foxglove.FrameTransform``, JSON) for N samples: 3 per sample, sample
    by sample, in the order site -> cabin, cabin -> ab_rotator, ab_rotator -> feed.

    ``t_ns`` (N,) int ns since the Unix epoch; ``cabin_center`` (N, 3) m, site frame; ``R_C``,
    ``R_AB`` (N, 3, 3); ``ab_offset`` ((3,) or (N, 3)) m, cabin frame; ``feed_offset`` ((3,) or
    (N, 3)) m, rotator frame; ``multibeam_angle`` (N,) rad about the feed's z axis. Any subset
    of the setpoint samples may be passed (e.g. every tenth, for 1 Hz). Message ``k`` of sample
    ``i`` is ``out[3 i + k]``; its log time should be ``t_ns[i]``.
    """
    t = np.asarray(t_ns, dtype=np.int64).ravel()
    n = t.size
    angle = np.asarray(multibeam_angle, dtype=float).reshape(n)
    frames = [(FRAME_IDS[0], FRAME_IDS[1], np.asarray(cabin_center, float), R_C),
              (FRAME_IDS[1], FRAME_IDS[2], _rows3(ab_offset, n), R_AB),
              (FRAME_IDS[2], FRAME_IDS[3], _rows3(feed_offset, n), _rz(angle))]
    per_frame = []
    for parent, child, trans, rot in frames:
        per_frame.append(
            _FrameMessage(n).time("timestamp", t)
            .literal("parent_frame_id", f'"{parent}"').literal("child_frame_id", f'"{child}"')
            .vector("translation", np.asarray(trans).reshape(n, 3))
            .quaternion("rotation", np.asarray(rot, float).reshape(n, 3, 3)).encode())
    return [m for row in zip(*per_frame) for m in row]


def tf_messages(t_ns, messages: list[bytes], topic: str = TF_TOPIC):
    """``(log_time_ns, topic, data)`` triples for :func:`encode_tf`'s output, in time order
    (the form :meth:`~fastplan_cli.output.mcap_io.PlanWriter.write_rows` takes as ``extra``)."""
    times = np.asarray(t_ns, dtype=np.int64).ravel().tolist()
    return [(times[i // 3], topic, m) for i, m in enumerate(messages)]


# ---------------------------------------------------------------------------------------------
# Scene entities

_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
             "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
               "models")

COLORS = {
    "reflector": (0.62, 0.66, 0.72, 0.35), "rim": (0.85, 0.87, 0.9, 1.0),
    "focal_cap": (0.3, 0.55, 0.95, 0.18), "focal_edge": (0.45, 0.65, 1.0, 0.9),
    "tower": (0.55, 0.5, 0.45, 1.0), "cable": (0.95, 0.65, 0.15, 1.0),
    "cabin": (0.78, 0.8, 0.86, 0.9), "anchor": (0.95, 0.65, 0.15, 1.0),
    "horn": (0.9, 0.9, 0.95, 1.0), "feed_axis": (0.3, 0.9, 0.4, 1.0),
    "receiver_x": (0.95, 0.3, 0.3, 1.0), "label": (1.0, 1.0, 1.0, 1.0),
}
SEGMENT_COLORS = {
    "observe": (0.2, 0.9, 0.3, 1.0), "start": (0.95, 0.85, 0.2, 1.0),
    "termination": (0.95, 0.55, 0.15, 1.0), "switch_line": (0.35, 0.6, 1.0, 1.0),
    "switch_focal": (0.55, 0.45, 1.0, 1.0), "hold": (0.7, 0.7, 0.7, 1.0),
    "transition": (0.2, 0.85, 0.9, 1.0),
}


def _rgba(c) -> dict:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _xyz(v) -> dict:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _points(pts) -> list[dict]:
    return [_xyz(p) for p in np.round(np.asarray(pts, float), DRAWING_DECIMALS).tolist()]


def _pose(position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0, 1.0)) -> dict:
    return {"position": _xyz([float(v) for v in position]),
            "orientation": dict(zip("xyzw", [float(v) for v in orientation]))}


def _entity(t_ns: int, frame: str, entity_id: str, frame_locked: bool = False,
            **primitives) -> dict:
    """A ``foxglove.SceneEntity`` with every field the schema requires (lifetime 0: it stays
    until replaced)."""
    return {"timestamp": stamp(t_ns), "frame_id": frame, "id": entity_id,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked, "metadata": [],
            **{k: primitives.get(k, []) for k in _PRIMITIVES}}


def _line(points, color, thickness: float, kind: int = 0, scale_invariant: bool = True) -> dict:
    """A ``foxglove.LinePrimitive``: kind 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST."""
    return {"type": kind, "pose": _IDENTITY, "thickness": thickness,
            "scale_invariant": scale_invariant, "points": _points(points),
            "color": _rgba(color), "colors": [], "indices": []}


def _cylinder(center, size, color, bottom_scale=1.0, top_scale=1.0) -> dict:
    return {"pose": _pose(center), "size": _xyz([float(s) for s in size]),
            "bottom_scale": bottom_scale, "top_scale": top_scale, "color": _rgba(color)}


def _arrow(orientation, length, color) -> dict:
    return {"pose": _pose((0.0, 0.0, 0.0), orientation), "shaft_length": length,
            "shaft_diameter": length / 40, "head_length": length / 8,
            "head_diameter": length / 16, "color": _rgba(color)}


def _text(position, text: str) -> dict:
    return {"pose": _pose(position), "billboard": True, "font_size": 14.0,
            "scale_invariant": True, "color": _rgba(COLORS["label"]), "text": text}


def cap_mesh(radius: float, polar_max: float, rings: int = 12, segments: int = 48):
    """A triangulated spherical cap around the lowest point of a sphere centred at the origin:
    ``(points (P, 3), indices (3 T,))``, every point at ``radius`` and at most ``polar_max``
    (rad) from the downward vertical. Triangles wind counter-clockwise seen from the sphere's
    centre (their normals point into the bowl)."""
    theta = polar_max * np.arange(1, rings + 1) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.sin(theta)[:, None] * np.cos(phi), np.sin(theta)[:, None] * np.sin(phi),
                     -np.cos(theta)[:, None] * np.ones_like(phi)], axis=-1)
    points = radius * np.concatenate([[[0.0, 0.0, -1.0]], ring.reshape(-1, 3)])
    j = np.arange(segments)
    nxt = (j + 1) % segments
    tris = [np.stack([np.zeros(segments, int), 1 + j, 1 + nxt], axis=1)]
    for k in range(rings - 1):
        inner, outer = 1 + k * segments, 1 + (k + 1) * segments
        tris.append(np.stack([inner + j, outer + j, outer + nxt], axis=1))
        tris.append(np.stack([inner + j, outer + nxt, inner + nxt], axis=1))
    return points, np.concatenate(tris).ravel()


def _circle(radius: float, z: float, n: int = 96) -> np.ndarray:
    phi = 2 * np.pi * np.arange(n) / n
    return np.stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n, z)], axis=1)


@dataclass(frozen=True)
class Drawing:
    """What ``/telescope`` draws, from the config: sphere radius, rim diameter (None: the
    reflector is not drawn), focal-surface radius and the zenith-angle limit that bounds the
    focal cap, the towers' exit points (6, 3) and the cabin anchors (6, 3, cabin frame), m and
    rad."""

    reflector_radius: float
    aperture: float | None
    focal_surface_radius: float
    max_zenith_angle: float
    towers: np.ndarray
    anchors: np.ndarray

    @classmethod
    def of(cls, config) -> "Drawing":
        g = config.geometry
        return cls(config.reflector_radius, config.reflector_aperture,
                   config.focal_surface_radius, config.max_zenith_angle,
                   np.asarray(g.towers, float), np.asarray(g.anchors, float))

    @property
    def rim_z(self) -> float:
        """Height of the reflector's rim in the site frame (the towers are drawn from it)."""
        if self.aperture is None:
            return -self.reflector_radius
        return -math.sqrt(self.reflector_radius ** 2 - (self.aperture / 2) ** 2)


def _reflector(t_ns: int, d: Drawing) -> list[dict]:
    out = []
    if d.aperture is not None:
        rim = d.aperture / 2
        pts, idx = cap_mesh(d.reflector_radius, math.asin(rim / d.reflector_radius))
        out.append(_entity(t_ns, "site", "reflector", triangles=[
            {"pose": _IDENTITY, "points": _points(pts), "color": _rgba(COLORS["reflector"]),
             "colors": [], "indices": idx.tolist()}],
            lines=[_line(_circle(rim, d.rim_z), COLORS["rim"], 2.0, kind=1)]))
    r, za = d.focal_surface_radius, d.max_zenith_angle
    pts, idx = cap_mesh(r, za, rings=8)
    out.append(_entity(t_ns, "site", "focal_cap", triangles=[
        {"pose": _IDENTITY, "points": _points(pts), "color": _rgba(COLORS["focal_cap"]),
         "colors": [], "indices": idx.tolist()}],
        lines=[_line(_circle(r * math.sin(za), -r * math.cos(za)), COLORS["focal_edge"], 1.5,
                     kind=1)]))
    return out


def _towers(t_ns: int, d: Drawing) -> dict:
    cylinders, texts = [], []
    for k, (x, y, z) in enumerate(d.towers.tolist()):
        h = z - d.rim_z
        cylinders.append(_cylinder((x, y, d.rim_z + h / 2), (TOWER_DIAMETER, TOWER_DIAMETER, h),
                                   COLORS["tower"]))
        texts.append(_text((x, y, z + 12.0), f"cable {k + 1}"))
    return _entity(t_ns, "site", "towers", cylinders=cylinders, texts=texts)


def _mechanisms(t_ns: int, d: Drawing) -> list[dict]:
    """The cabin (a disc through its anchor points, in frame ``cabin``) and the feed (a horn
    opening towards the reflector, its axis towards the source, and the receiver's +x reference
    axis, in frame ``feed``), each following its frame."""
    radius = float(np.max(np.hypot(d.anchors[:, 0], d.anchors[:, 1])))
    anchors = unique_rows(np.round(d.anchors, 6))
    cabin = _entity(t_ns, FRAME_IDS[1], "cabin", True,
                    cylinders=[_cylinder((0.0, 0.0, 0.0), (2 * radius, 2 * radius,
                                                           CABIN_THICKNESS), COLORS["cabin"])],
                    spheres=[{"pose": _pose(a), "size": _xyz([1.0, 1.0, 1.0]),
                              "color": _rgba(COLORS["anchor"])} for a in anchors.tolist()])
    s = math.sqrt(0.5)
    feed = _entity(t_ns, FRAME_IDS[3], "feed", True,
                   cylinders=[_cylinder((0.0, 0.0, -HORN_DIAMETER / 2),
                                        (HORN_DIAMETER,) * 3, COLORS["horn"], bottom_scale=1.0,
                                        top_scale=0.3)],
                   arrows=[_arrow((0.0, -s, 0.0, s), FEED_AXIS_LENGTH, COLORS["feed_axis"]),
                           _arrow((0.0, 0.0, 0.0, 1.0), FEED_AXIS_LENGTH / 2,
                                  COLORS["receiver_x"])])
    return [cabin, feed]


def encode_telescope(t_ns: int, drawing: Drawing) -> bytes:
    """The ``/telescope`` message (``foxglove.SceneUpdate``): reflector, rim, focal cap and
    towers in ``site``; cabin and feed frame-locked in their own frames."""
    import orjson
    t = int(t_ns)
    entities = _reflector(t, drawing) + [_towers(t, drawing)] + _mechanisms(t, drawing)
    return orjson.dumps({"deletions": [], "entities": entities})


def path_points(segment, step_ns: int = PATH_STEP_NS) -> np.ndarray:
    """Feed positions (K, 3) along one segment: its start, every ``step_ns`` after it, and its
    end."""
    t = np.arange(segment.start_ns, segment.end_ns, step_ns, dtype=np.int64)
    t = np.append(t, np.int64(segment.end_ns))
    return segment.feed.at(t).p


def encode_feed_path(t_ns: int, segments, step_ns: int = PATH_STEP_NS) -> bytes:
    """The ``/feed_path`` message (``foxglove.SceneUpdate``): the feed's planned path in
    ``site``, one line strip per segment, coloured by its kind (:data:`SEGMENT_COLORS`)."""
    import orjson
    lines = [_line(path_points(s, step_ns), SEGMENT_COLORS[s.kind], 2.0) for s in segments]
    return orjson.dumps({"deletions": [],
                         "entities": [_entity(int(t_ns), "site", "feed_path", lines=lines)]})


def cable_polylines(anchor_points: np.ndarray, towers: np.ndarray, catenary=None,
                    points_per_cable: int = CABLE_POINTS) -> np.ndarray:
    """Points (N, 6, K, 3), m, site frame, along each cable from its cabin anchor to its tower
    exit point: the elastic catenary's shape (:func:`.mechanisms.catenary.end_offsets` at
    Lagrangian coordinates ``s = 0 .. L0``) if ``catenary`` (a
    :class:`~fastplan_cli.mechanisms.catenary.Catenary` with arrays (N, 6)) is given, else the
    straight chord. ``anchor_points`` (N, 6, 3), ``towers`` (6, 3)."""
    r = np.asarray(anchor_points, float)
    d = np.asarray(towers, float)[None] - r
    frac = np.linspace(0.0, 1.0, points_per_cable)
    if catenary is None:
        return r[:, :, None, :] + frac[None, None, :, None] * d[:, :, None, :]
    span = np.hypot(d[..., 0], d[..., 1])
    e = np.zeros_like(d)
    e[..., 0], e[..., 1] = d[..., 0] / span, d[..., 1] / span
    s = frac * np.asarray(catenary.unstrained_length)[..., None]
    H, V, w, EA = (np.asarray(a)[..., None] for a in (
        catenary.horizontal_force, catenary.vertical_force, catenary.weight,
        catenary.stiffness))
    x, z = end_offsets(H, V, s, w, EA)
    return r[:, :, None, :] + x[..., None] * e[:, :, None, :] + z[..., None] * np.array(
        [0.0, 0.0, 1.0])


def encode_cables(t_ns, anchor_points, towers, catenary=None,
                  points_per_cable: int = CABLE_POINTS, thickness: float = 0.5) -> list[bytes]:
    """``/scene`` messages (``foxglove.SceneUpdate``), one per sample: entity ``cables``, six
    LINE_STRIP polylines (:func:`cable_polylines`, rounded to 1 mm) in frame ``site``, each
    replacing the previous (lifetime 0). ``t_ns`` (N,) int ns; ``anchor_points`` (N, 6, 3) m;
    ``towers`` (6, 3) m; ``catenary``: the ropes (arrays (N, 6)) or None for straight chords.

    Encoded column by column like the setpoints (one text template, each coordinate column
    formatted once), since it is written at the ``/tf`` rate."""
    import orjson
    t = np.asarray(t_ns, dtype=np.int64).ravel()
    pts = np.round(cable_polylines(anchor_points, towers, catenary, points_per_cable),
                   DRAWING_DECIMALS)
    n, cables, k = pts.shape[:3]
    head = _entity(0, "site", "cables")
    del head["timestamp"], head["lines"]
    strip = _line(np.zeros((0, 3)), COLORS["cable"], thickness, scale_invariant=False)
    del strip["points"]
    point = b'{"x":%s,"y":%s,"z":%s}'
    line = (orjson.dumps(strip)[:-1] + b',"points":[' + b",".join([point] * k) + b"]}")
    template = (b'{"deletions":[],"entities":[' + orjson.dumps(head)[:-1]
                + b',"timestamp":{"sec":%s,"nsec":%s},"lines":['
                + b",".join([line] * cables) + b"]}]}")
    sec, nsec = split_time(t)
    flat = pts.reshape(n, -1)
    columns = [_integers(sec), _integers(nsec)] + [column(flat[:, c])
                                                   for c in range(flat.shape[1])]
    return [template % row for row in zip(*columns)]


# ---------------------------------------------------------------------------------------------
# /log


def encode_log(t_ns: int, level: int, name: str, text: str) -> bytes:
    """A ``/log`` message (``foxglove.Log``): ``level`` INFO or WARNING, ``name`` the part of
    fastplan that speaks (shown and filterable in Foxglove's Log panel)."""
    import orjson
    return orjson.dumps({"timestamp": stamp(t_ns), "level": level, "message": text,
                         "name": name, "file": "", "line": 0})


def segment_text(segment) -> str:
    """One line for a segment's start, e.g. ``switch_focal to m31, 271.4 s, limited by
    feed`` or ``transition m31 row 3, 17.6 s``."""
    target = f"to {segment.observation}" if segment.kind.startswith("switch") else \
        segment.observation
    extra = "".join(f" {x}" for x in (segment.label,) if x) + \
        (f" row {segment.row}" if segment.row is not None else "")
    text = f"{segment.kind} {target}{extra}, {segment.duration_s:.1f} s"
    who = segment.info.get("limited_by")
    return f"{text}, limited by {who}" if who else text


# ---------------------------------------------------------------------------------------------
# The layout

LAYOUT_FILE = "foxglove-layout.json"


def layout_bytes() -> bytes:
    """The Foxglove layout shipped with fastplan (``foxglove-layout.json``, package data), as
    Foxglove imports it: ``configById`` of the panels and the ``layout`` tree."""
    import importlib.resources
    return importlib.resources.files(__package__).joinpath(LAYOUT_FILE).read_bytes()
