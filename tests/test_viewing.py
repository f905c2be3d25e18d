"""Opening a plan in Foxglove: the shipped layout names only topics, message paths and frames
that a plan has; the pictures and frames start at the plan's first instant; /log says what the
plan does; the plot-friendly fields agree with the setpoints they restate; every channel numbers
its messages from 1."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from fastplan_cli.app import run_plan
from fastplan_cli.cli import main
from fastplan_cli.input.config import load_config
from fastplan_cli.output import foxglove
from planio import read_plan

ROOT = Path(__file__).resolve().parents[1]
REQUEST = ("version: 1\nrate: {rate}\n{config}observations:\n  - name: src\n    mode: track\n"
           "    target: {{ra: \"05h42m36.1s\", dec: \"+49d51m07s\"}}\n"
           "    start: 2026-12-13T15:00:00Z\n    duration: 2 min\n")


def plan_request(tmp_path, config_line="", scene=True, rate="10 Hz"):
    req = tmp_path / "r.yaml"
    req.write_text(REQUEST.format(config=config_line, rate=rate))
    out = tmp_path / "r.mcap"
    run_plan(req, out, None, None, None, scene=scene)
    return out


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    return plan_request(tmp_path_factory.mktemp("viewing"))


@pytest.fixture(scope="module")
def plan(plan_file):
    return read_plan(plan_file)


# ---------------------------------------------------------------------------------------------
# The layout

PANEL_TYPES = {"Tab", "3D", "Plot", "StateTransitions", "RawMessages", "RosOut"}
# Foxglove message paths as the layout uses them: a topic, then fields and indices.
MESSAGE_PATH = re.compile(r"^(/[A-Za-z0-9_/]+?)((?:\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])+)$")
ACCESSOR = re.compile(r"\.([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def resolve(path: str, plan) -> list:
    """The values a Foxglove message path picks from every message of its topic."""
    m = MESSAGE_PATH.match(path)
    assert m, f"not a message path: {path!r}"
    topic, rest = m.groups()
    assert topic in plan.topics, f"{path}: no topic {topic}"
    values = []
    for _, msg in plan.topics[topic]:
        for name, index in ACCESSOR.findall(rest):
            msg = msg[name] if name else msg[int(index)]
        values.append(msg)
    return values


def panels(node):
    """Panel ids of a layout tree (a panel id or a split with first and second)."""
    if isinstance(node, str):
        yield node
    elif node is not None:
        yield from panels(node["first"])
        yield from panels(node["second"])


def test_layout_is_printed_and_shipped():
    out = CliRunner().invoke(main, ["layout"])
    assert out.exit_code == 0
    assert json.loads(out.output) == json.loads(foxglove.layout_bytes())
    assert out.output.encode() == foxglove.layout_bytes()


def test_every_topic_path_and_frame_of_the_layout_is_in_a_plan(plan):
    layout = json.loads(foxglove.layout_bytes())
    configs = layout["configById"]
    used = list(panels(layout["layout"]))
    for pid in list(used):
        if pid.startswith("Tab!"):
            for tab in configs[pid]["tabs"]:
                used += list(panels(tab["layout"]))
    assert sorted(used) == sorted(configs), "every panel is placed once, and only those"
    assert {pid.split("!")[0] for pid in used} == PANEL_TYPES
    cfg = load_config("fast")
    frames = {m["child_frame_id"] for _, m in plan.topics["/tf"]} | {"site"}
    for pid, conf in configs.items():
        kind = pid.split("!")[0]
        if kind == "3D":
            assert conf["followTf"] in frames
            assert set(conf["topics"]) <= set(plan.topics)
            assert plan.schemas[next(iter(conf["topics"]))][0] == "foxglove.SceneUpdate"
        elif kind == "Plot":
            assert conf["xAxisVal"] == "timestamp"
            for p in conf["paths"]:
                try:
                    ref = float(p["value"])
                except ValueError:
                    values = resolve(p["value"], plan)
                    assert values and all(isinstance(v, float) for v in values), p["value"]
                    continue
                # A number is a reference line: one of the default config's limits.
                limits = {"tension_min": cfg.tension_min, "tension_max": cfg.tension_max,
                          "range": math.degrees(cfg.ab_rotator.range)}
                name = p["label"].split(" ")[0]
                assert abs(ref) == pytest.approx(limits[name]), p
        elif kind == "StateTransitions":
            for p in conf["paths"]:
                values = resolve(p["value"], plan)
                assert values and all(isinstance(v, str) for v in values)
        elif kind == "RawMessages":
            assert conf["topicPath"] in plan.topics
        elif kind == "RosOut":
            assert plan.schemas[conf["topicToRender"]][0] == "foxglove.Log"
    speed = configs["Plot!feedspeed"]["paths"]
    assert [p["value"] for p in speed] == ["/feed.speed", "/feed.speed_limit"]


def test_the_layout_camera_sees_the_telescope():
    """The overview's camera, placed as Foxglove's 3D panel places it (on a sphere about the
    followed frame's origin: phi from its +z, thetaOffset 0 on its -y side, looking at the
    origin), has the reflector's rim, the reflector's lowest point and every tower inside its
    view, in a panel 1.5 times as wide as high: the root frame's origin, the sphere centre,
    is 158 m above the cabin."""
    layout = json.loads(foxglove.layout_bytes())
    cam = layout["configById"]["3D!overview"]["cameraState"]
    assert layout["configById"]["3D!overview"]["followMode"] == "follow-position"
    d = foxglove.Drawing.of(load_config("fast"))
    cabin = np.array([0.0, 0.0, -162.15 + 4.5])     # at the zenith (park: zero tilt)
    phi, theta = math.radians(cam["phi"]), math.radians(cam["thetaOffset"])
    eye = cabin + cam["distance"] * np.array([-math.sin(phi) * math.sin(theta),
                                              -math.sin(phi) * math.cos(theta), math.cos(phi)])
    forward = (cabin - eye) / np.linalg.norm(cabin - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    points = np.concatenate([foxglove._circle(d.aperture / 2, d.rim_z), d.towers,
                             [[0.0, 0.0, -d.reflector_radius]]])
    c = (points - eye) @ np.stack([right, up, forward]).T
    half = math.tan(math.radians(cam["fovy"]) / 2)
    x, y = c[:, 0] / c[:, 2] / half, c[:, 1] / c[:, 2] / half
    assert np.all(c[:, 2] > 0) and np.abs(x).max() < 1.5 * 0.95 and np.abs(y).max() < 0.95
    # ... and fills most of it.
    assert np.abs(x).max() > 1.5 * 0.6


# ---------------------------------------------------------------------------------------------
# Frames, pictures and log from the first instant


def test_frames_and_pictures_start_at_the_first_instant(plan):
    first, last = plan.times("/feed")[[0, -1]]
    assert first % 1_000_000_000 != 0     # the case that used to draw nothing until a second
    tf = plan.times("/tf")
    assert tf[0] == first and tf[-1] == last
    assert sorted(set(tf.tolist()) - {first, last}) == [t for t in plan.times("/feed").tolist()
                                                       if t % 1_000_000_000 == 0]
    assert np.array_equal(np.unique(tf), plan.times("/scene"))
    for topic in ("/telescope", "/feed_path"):
        assert plan.times(topic).tolist() == [first]
    # The cabin and the feed follow their frames: drawn once, frame-locked.
    ents = {e["id"]: e for e in plan.topics["/telescope"][0][1]["entities"]}
    assert ents["cabin"]["frame_locked"] and ents["cabin"]["frame_id"] == "cabin"
    assert ents["feed"]["frame_locked"] and ents["feed"]["frame_id"] == "feed"


def test_every_channel_numbers_its_messages_from_one(plan_file):
    seqs: dict = {}
    with open(plan_file, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            seqs.setdefault(channel.topic, []).append(message.sequence)
    assert {"/feed", "/tf", "/scene", "/telescope", "/feed_path", "/log"} <= set(seqs)
    for topic, s in seqs.items():
        assert s == list(range(1, len(s) + 1)), topic


def test_log_says_each_segment_and_the_end(plan):
    log = plan.topics["/log"]
    segs = plan.topics["/segments"]
    assert len(log) == len(segs) + 1
    for (t, m), (ts, s) in zip(log, segs):
        assert t == ts == s["start_ns"] and m["level"] == foxglove.INFO
        assert m["message"].startswith(f"{s['kind']} ")
        assert f", {s['duration_s']:.1f} s" in m["message"]
    info = {(d["kind"], d["observation"]): d
            for d in json.loads(plan.metadata["fastplan"]["segments_info"])}
    switch = next(m for _, m in log if m["message"].startswith("switch_focal"))
    assert switch["message"].endswith(f"limited by {info[('switch_focal', 'src')]['limited_by']}")
    t_end, end = log[-1]
    assert t_end == plan.times("/feed")[-1] and end["message"].startswith("end of plan at ")
    assert end["message"].endswith("no warnings")


def test_warnings_are_logged_at_their_instant(tmp_path):
    text = (ROOT / "configs" / "fast.yaml").read_text()
    cfg = tmp_path / "warn.yaml"
    cfg.write_text(text.replace("tension_check: error", "tension_check: warn")
                   .replace("tension_min: 120 kN", "tension_min: 140 kN"))
    # (at 1 Hz: the instant of the first low tension is a sample at any rate)
    plan = read_plan(plan_request(tmp_path, f"config: {cfg}\n", scene=False, rate="1 Hz"))
    warned = plan.metadata["fastplan"]["warnings"].split("\n")
    logged = [(t, m) for t, m in plan.topics["/log"] if m["level"] == foxglove.WARNING]
    assert [m["message"] for _, m in logged] == warned
    feed_t = plan.times("/feed")
    low = plan.arr("/cable_robot", "cable_tensions").min(axis=1)
    t_first_low = feed_t[np.argmax(low < 140e3 * (1 - 1e-9))]
    (t, m), = logged
    assert m["name"] == "checks" and t == t_first_low
    assert plan.topics["/log"][-1][1]["message"].endswith("1 warning")
    assert "/tf" in plan.topics and "/scene" not in plan.topics


# ---------------------------------------------------------------------------------------------
# Plot-friendly fields


def test_magnitudes_limits_and_degrees_restate_the_setpoints(plan):
    cfg = load_config("fast")
    for key, vec in (("speed", "velocity"), ("acceleration_magnitude", "acceleration"),
                     ("jerk_magnitude", "jerk")):
        np.testing.assert_allclose(plan.num("/feed", key),
                                   np.linalg.norm(plan.vec("/feed", vec), axis=1), rtol=1e-15)
    kinds = plan.column("/feed", "segment")
    group = {"switch_line": "switch", "switch_focal": "switch", "hold": "observe"}
    for key, attr in (("speed_limit", "speed"), ("acceleration_limit", "acceleration"),
                      ("jerk_limit", "jerk")):
        expected = [getattr(cfg.feed_limits[group.get(k, k)], attr) for k in kinds]
        assert plan.num("/feed", key).tolist() == expected
    assert np.all(plan.num("/feed", "speed") <= plan.num("/feed", "speed_limit") * (1 + 1e-9))
    pairs = {"/feed": ["tilt_azimuth", "tilt", "torsion", "zenith_angle", "ra", "dec"],
             "/cable_robot": ["cabin_tilt_azimuth", "cabin_tilt",
                              ("cabin_angular_rate", "cabin_angular_rate_deg_per_s"),
                              ("cabin_angular_accel", "cabin_angular_accel_deg_per_s2")],
             "/ab_rotator": ["theta_a", "theta_b", ("rate_a", "rate_a_deg_per_s"),
                             ("rate_b", "rate_b_deg_per_s"), ("accel_a", "accel_a_deg_per_s2"),
                             ("accel_b", "accel_b_deg_per_s2")],
             "/multibeam": ["angle", ("rate", "rate_deg_per_s"), ("accel", "accel_deg_per_s2")]}
    for topic, names in pairs.items():
        for name in names:
            rad, deg = name if isinstance(name, tuple) else (name, f"{name}_deg")
            # A reading to 10 significant digits: within half a unit of the 10th digit.
            np.testing.assert_allclose(plan.num(topic, deg), np.degrees(plan.num(topic, rad)),
                                       rtol=5.0001e-10, atol=0)


def test_significant_digits():
    from fastplan_cli.output.encoding import Message, significant
    x = np.array([7.4244901076543, -0.000261056398987, 1e-300, 0.0, -0.0, np.nan, 123456789012.5])
    assert significant(x, 10)[:4].tolist() == [7.424490108, -0.000261056399, 1e-300, 0.0]
    assert np.isnan(significant(x, 10)[5]) and significant(x, 10)[6] == 123456789000.0
    (text,) = Message(1).degrees("a_deg", [math.radians(7.4244901076543)]).encode()
    assert text == b'{"a_deg":7.424490108}'
