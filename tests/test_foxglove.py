"""Foxglove topics: /tf and /scene written to an MCAP, read back, validated against Foxglove's
schemas, and checked against the kinematic chain and the catenary statics."""

import io
import json
import math

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from fastplan_cli.output import foxglove
from fastplan_cli.input.config import load_config
from fastplan_cli.mechanisms import chain, statics

T0_NS = 1_767_225_600_123_456_789   # 2026-01-01T00:00:00.123456789Z


@pytest.fixture(scope="module")
def cfg():
    return load_config("fast")


def random_poses(cfg, n, seed=3):
    rng = np.random.default_rng(seed)
    za = cfg.max_zenith_angle * np.sqrt(rng.uniform(0, 1, n))
    az = rng.uniform(0, 2 * np.pi, n)
    s = np.stack([np.sin(za) * np.sin(az), np.sin(za) * np.cos(az), np.cos(za)], axis=-1)
    s[0] = [0.0, 0.0, 1.0]   # the zenith, where R_C is the identity
    # Off the surface too (switch lines): the chain holds anywhere.
    radius = cfg.focal_surface_radius + rng.uniform(-5.0, 10.0, n)
    return chain.inverse(-radius[:, None] * s, cfg.geometry), rng.uniform(-np.pi / 2,
                                                                           np.pi / 2, n)


def write_and_read(topics):
    """Write ``{topic: (schema, [(log_time, bytes)])}`` to an in-memory MCAP; read it back as
    ``{topic: [(schema_name, log_time, decoded)]}``."""
    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="", library="fastplan test")
    channels = {}
    for topic, (schema, _) in topics.items():
        sid = w.register_schema(name=schema["title"], encoding="jsonschema",
                                data=json.dumps(schema).encode())
        channels[topic] = w.register_channel(topic=topic, message_encoding="json",
                                             schema_id=sid)
    for topic, (_, msgs) in topics.items():
        for t, data in msgs:
            w.add_message(channels[topic], log_time=t, data=data, publish_time=t)
    w.finish()
    buf.seek(0)
    out = {}
    for schema, channel, message in make_reader(buf).iter_messages():
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        out.setdefault(channel.topic, []).append(
            (schema.name, json.loads(schema.data), message.log_time, json.loads(message.data)))
    return out


def quat_matrix(q):
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def check_time(stamp, log_time):
    assert set(stamp) == {"sec", "nsec"}
    assert type(stamp["sec"]) is int and type(stamp["nsec"]) is int
    assert 0 <= stamp["nsec"] < 1_000_000_000 and stamp["sec"] >= 0
    assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == log_time


# sha256 of the shipped schemas: Foxglove's as published (foxglove_schemas/README.md), unedited.
PUBLISHED = {
    "FrameTransform": "2e69a6dede05bd8f860ac8492cb482c01ced5038281b7e8909648dab2f203c7a",
    "SceneUpdate": "bc563208a8b4bb2eaecd17713405ef2d9ba87264ac73ae375ba5ab30368c8991",
    "Log": "9602ec5df10d88c9da8b73b1979f9eeaa32802de744ba1f7887dfc3a09b4d932"}


def objects(schema, path="$"):
    """Every object node of a JSON schema (with its path)."""
    if isinstance(schema, dict):
        if schema.get("type") == "object":
            yield path, schema
        for k, v in schema.items():
            yield from objects(v, f"{path}.{k}")
    elif isinstance(schema, list):
        for i, v in enumerate(schema):
            yield from objects(v, f"{path}[{i}]")


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_schemas_are_foxgloves_as_published(name):
    import hashlib
    from importlib.resources import files
    data = files("fastplan_cli.output").joinpath("foxglove_schemas", f"{name}.json").read_bytes()
    assert hashlib.sha256(data).hexdigest() == PUBLISHED[name]
    schema = foxglove.schema(name)
    assert schema["title"] == f"foxglove.{name}"
    jsonschema.Draft202012Validator.check_schema(schema)
    # Every field is required, down to the primitives (time objects aside, as published).
    for path, node in objects(schema):
        if node.get("title") not in ("time", "duration"):
            assert set(node.get("required", ())) == set(node["properties"]), path


def test_tf_round_trip_reproduces_the_chain(cfg):
    n = 25
    ps, mb = random_poses(cfg, n)
    g = cfg.geometry
    # Any subset of samples at any instants, e.g. 1 Hz with an odd nanosecond phase.
    t_ns = T0_NS + np.arange(n, dtype=np.int64) * 1_000_000_000
    msgs = foxglove.encode_tf(t_ns, ps.cabin_center, ps.cabin_rotation, g.ab_offset,
                              ps.ab_rotation, g.feed_offset, mb)
    assert len(msgs) == 3 * n
    extra = foxglove.tf_messages(t_ns, msgs)
    assert [e[0] for e in extra] == sorted(e[0] for e in extra)
    ft = foxglove.schema("FrameTransform")
    back = write_and_read({"/tf": (ft,
                                   [(t, m) for t, _, m in extra])})["/tf"]
    assert len(back) == 3 * n
    validator = jsonschema.Draft202012Validator(ft)
    order = [("site", "cabin"), ("cabin", "ab_rotator"), ("ab_rotator", "feed")]
    for i in range(n):
        R = np.eye(3)
        x = np.zeros(3)
        for k in range(3):
            name, schema, log_time, m = back[3 * i + k]
            assert name == "foxglove.FrameTransform" and schema == ft
            validator.validate(m)
            assert set(m) == {"timestamp", "parent_frame_id", "child_frame_id", "translation",
                              "rotation"}
            check_time(m["timestamp"], log_time)
            assert log_time == t_ns[i]
            assert (m["parent_frame_id"], m["child_frame_id"]) == order[k]
            q = m["rotation"]
            assert set(q) == {"x", "y", "z", "w"} and set(m["translation"]) == {"x", "y", "z"}
            assert all(type(v) is float for v in (*q.values(), *m["translation"].values()))
            assert np.hypot.reduce(list(q.values())) == pytest.approx(1.0, abs=1e-12)
            t = np.array([m["translation"][c] for c in "xyz"])
            # Child -> parent: x_parent = R x_child + t, composed down the chain.
            x = x + R @ t
            R = R @ quat_matrix(q)
        assert np.max(np.abs(x - ps.feed[i])) < 1e-9
        np.testing.assert_allclose(R[:, 2], ps.axis[i], atol=1e-12)
        expected = ps.cabin_rotation[i] @ ps.ab_rotation[i] @ foxglove._rz(mb[i])
        np.testing.assert_allclose(R, expected, atol=1e-12)


def test_tf_refuses_times_before_1970():
    with pytest.raises(ValueError, match="1970"):
        foxglove.encode_tf(np.array([-1]), np.zeros((1, 3)), np.eye(3)[None], np.zeros(3),
                           np.eye(3)[None], np.zeros(3), np.zeros(1))




def scene_entities(data: bytes) -> dict:
    """Decode a SceneUpdate, validate it against Foxglove's schema, entities by id."""
    m = json.loads(data)
    jsonschema.Draft202012Validator(foxglove.schema("SceneUpdate")).validate(m)
    assert m["deletions"] == []
    return {e["id"]: e for e in m["entities"]}


def xyz(points):
    return np.array([[p["x"], p["y"], p["z"]] for p in points])


def test_cables_sag_along_their_catenaries(cfg):
    n = 4
    ps, _ = random_poses(cfg, n, seed=8)
    g = cfg.geometry
    rope = statics.Rope(cfg.cable_linear_density, cfg.cable_ea)
    com = cfg.masses.center_of_mass(ps.cabin_center, ps.cabin_rotation, ps.ab_rotation)
    res = statics.catenary_statics(ps.anchor_points, g.towers, com, cfg.cabin_mass, rope)
    t_ns = T0_NS + np.arange(n, dtype=np.int64) * 1_000_000_000
    for catenary in (res.catenary, None):
        msgs = foxglove.encode_cables(t_ns, ps.anchor_points, g.towers, catenary)
        assert len(msgs) == n
        for i, data in enumerate(msgs):
            ents = scene_entities(data)
            assert set(ents) == {"cables"}
            e = ents["cables"]
            check_time(e["timestamp"], t_ns[i])
            assert e["frame_id"] == "site" and e["frame_locked"] is False
            assert e["lifetime"] == {"sec": 0, "nsec": 0}
            assert len(e["lines"]) == 6 and all(ln["type"] == 0 for ln in e["lines"])
            for k, ln in enumerate(e["lines"]):
                pts = xyz(ln["points"])
                assert len(pts) == foxglove.CABLE_POINTS
                # Drawn to the millimetre: from the anchor to the tower.
                np.testing.assert_allclose(pts[0], ps.anchor_points[i, k], atol=5e-4)
                np.testing.assert_allclose(pts[-1], g.towers[k], atol=5e-4)
                chord = g.towers[k] - ps.anchor_points[i, k]
                dist = np.hypot(*(pts[:, :2] - pts[0, :2]).T)
                below = pts[:, 2] - (pts[0, 2] + dist * chord[2] / np.hypot(*chord[:2]))
                if catenary is None:
                    assert np.max(np.abs(below)) < 2e-3
                    continue
                side = np.cross(chord, [0.0, 0.0, 1.0])
                assert np.max(np.abs((pts - pts[0]) @ side)) < 2e-3 * np.linalg.norm(side)
                assert np.all(np.diff(dist) > 0) and np.all(below <= 2e-3)
                # 16 chords of the rope: its deepest drawn point is within 2 % of the sag.
                assert -below.min() == pytest.approx(res.sag[i, k], rel=0.02)


def test_telescope_is_drawn_from_the_config(cfg):
    d = foxglove.Drawing.of(cfg)
    assert d.aperture == 500.0 and d.reflector_radius == 300.0
    ents = scene_entities(foxglove.encode_telescope(T0_NS, d))
    assert set(ents) == {"reflector", "focal_cap", "towers", "cabin", "feed"}
    for e in ents.values():
        check_time(e["timestamp"], T0_NS)
        assert e["lifetime"] == {"sec": 0, "nsec": 0}
    rim_z = -math.sqrt(300.0 ** 2 - 250.0 ** 2)
    for name, radius, polar in (("reflector", 300.0, math.asin(250 / 300)),
                                ("focal_cap", cfg.focal_surface_radius, cfg.max_zenith_angle)):
        e = ents[name]
        assert e["frame_id"] == "site" and not e["frame_locked"]
        (tri,) = e["triangles"]
        pts, idx = xyz(tri["points"]), np.array(tri["indices"]).reshape(-1, 3)
        np.testing.assert_allclose(np.linalg.norm(pts, axis=1), radius, atol=1e-3)
        polar_of = np.arccos(np.clip(-pts[:, 2] / radius, -1, 1))
        assert polar_of.max() == pytest.approx(polar, abs=1e-5)
        assert idx.min() == 0 and idx.max() == len(pts) - 1
        # Each triangle's normal points into the bowl, towards the sphere's centre.
        a, b, c = pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]]
        normal = np.cross(b - a, c - a)
        assert np.all(np.einsum("ij,ij->i", normal, -(a + b + c) / 3) > 0)
        (edge,) = e["lines"]
        ring = xyz(edge["points"])
        assert edge["type"] == 1
        np.testing.assert_allclose(np.hypot(ring[:, 0], ring[:, 1]), radius * math.sin(polar),
                                   atol=1e-3)
        np.testing.assert_allclose(ring[:, 2], -radius * math.cos(polar), atol=1e-3)
    assert -300.0 * math.cos(math.asin(250 / 300)) == pytest.approx(rim_z)
    towers = ents["towers"]["cylinders"]
    for k, cyl in enumerate(towers):
        c, size = cyl["pose"]["position"], cyl["size"]
        top = np.array([c["x"], c["y"], c["z"] + size["z"] / 2])
        np.testing.assert_allclose(top, cfg.geometry.towers[k], atol=1e-9)
        assert c["z"] - size["z"] / 2 == pytest.approx(rim_z)
    assert [t["text"] for t in ents["towers"]["texts"]] == [f"cable {k}" for k in range(1, 7)]
    # The cabin and the feed are drawn in their own frames, at the identity, and follow them.
    for name, frame in (("cabin", "cabin"), ("feed", "feed")):
        assert ents[name]["frame_id"] == frame and ents[name]["frame_locked"] is True
    (disc,) = ents["cabin"]["cylinders"]
    assert disc["size"]["x"] == pytest.approx(13.0, abs=1e-3)
    assert xyz([disc["pose"]["position"]]).tolist() == [[0.0, 0.0, 0.0]]
    anchors = xyz([s["pose"]["position"] for s in ents["cabin"]["spheres"]])
    assert len(anchors) == 3
    np.testing.assert_allclose(np.hypot(anchors[:, 0], anchors[:, 1]), 6.5, atol=1e-3)
    axis, ref = ents["feed"]["arrows"]
    # Identity orientation points an arrow along +x; the feed axis arrow is turned onto +z.
    np.testing.assert_allclose(quat_matrix(axis["pose"]["orientation"]) @ [1, 0, 0], [0, 0, 1],
                               atol=1e-12)
    np.testing.assert_allclose(quat_matrix(ref["pose"]["orientation"]), np.eye(3))


def test_a_rim_wider_than_the_sphere_is_refused(tmp_path):
    from pathlib import Path

    from fastplan_cli.errors import RequestError
    text = (Path(__file__).resolve().parents[1] / "configs" / "fast.yaml").read_text()
    assert "  aperture: 500 m" in text
    path = tmp_path / "wide.yaml"
    path.write_text(text.replace("  aperture: 500 m", "  aperture: 700 m"))
    with pytest.raises(RequestError) as err:
        load_config(str(path))
    (problem,) = err.value.problems
    assert problem.field == "reflector.aperture" and "at most 600 m" in problem.message
    path.write_text(text.replace("  aperture: 500 m", "  # no rim"))
    assert foxglove.Drawing.of(load_config(str(path))).aperture is None


def test_feed_path_follows_each_segment(cfg, example_build):
    plan, _ = example_build("onoff")
    ents = scene_entities(foxglove.encode_feed_path(plan.start_ns, plan.segments))
    lines = ents["feed_path"]["lines"]
    assert len(lines) == len(plan.segments)
    for seg, ln in zip(plan.segments, lines):
        pts = xyz(ln["points"])
        n = -(-(seg.end_ns - seg.start_ns) // foxglove.PATH_STEP_NS) + 1
        assert len(pts) == n and ln["type"] == 0
        t = np.append(seg.start_ns + foxglove.PATH_STEP_NS * np.arange(n - 1), seg.end_ns)
        np.testing.assert_allclose(pts, seg.feed.at(t).p, atol=5e-4)
        assert tuple(ln["color"].values()) == foxglove.SEGMENT_COLORS[seg.kind]
    # The strips join: each segment ends where the next begins.
    for a, b in zip(lines, lines[1:]):
        np.testing.assert_allclose(xyz(a["points"])[-1], xyz(b["points"])[0], atol=1e-3)


def test_log_messages_follow_foxgloves_schema():
    validator = jsonschema.Draft202012Validator(foxglove.schema("Log"))
    m = json.loads(foxglove.encode_log(T0_NS, foxglove.WARNING, "checks", "a 'quoted' \"text\""))
    validator.validate(m)
    check_time(m["timestamp"], T0_NS)
    assert (m["level"], m["name"], m["message"]) == (3, "checks", "a 'quoted' \"text\"")

    from fastplan_cli.plan.timeline import Segment
    def seg(kind, **kw):
        return Segment(kind, "m31", 0, 271_400_000_000, None, None, **kw)
    assert foxglove.segment_text(seg("switch_focal", info={"limited_by": "feed"})) == \
        "switch_focal to m31, 271.4 s, limited by feed"
    assert foxglove.segment_text(seg("transition", row=3)) == "transition m31 row 3, 271.4 s"
    assert foxglove.segment_text(seg("observe", label="off")) == "observe m31 off, 271.4 s"
