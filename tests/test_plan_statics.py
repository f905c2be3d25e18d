"""Statics and frames on the written plan: the ropes re-solved from what the winches pay out
balance the cabin, tensions stay in the working range, /tf composes to the feed, and the
tension-optimal pose distribution keeps the slackest rope tighter than the fraction rule."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.errors import RequestError

from fastplan_cli.app import run_plan
from fastplan_cli.mechanisms import catenary, statics
from fastplan_cli.mechanisms.rotations import rot_x, rot_y, rot_z, tilt_torsion_matrix
from planio import read_plan

ROOT = Path(__file__).resolve().parents[1]


def request(tmp_path, config_line=""):
    path = tmp_path / "r.yaml"
    path.write_text(f"version: 1\nrate: 1 Hz\n{config_line}observations:\n  - name: src\n"
                    "    mode: track\n    target: {ra: \"05h42m36.1s\", dec: \"+49d51m07s\"}\n"
                    "    start: 2026-12-13T15:00:00Z\n    duration: 2 min\n")
    return path


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("statics")
    out = tmp / "p.mcap"
    run_plan(request(tmp), out, None, None, None, scene=True)
    return read_plan(out)


def test_ropes_from_the_payout_balance_the_cabin(plan):
    cfg = json.loads(plan.attachments["config.json"].data)
    towers, anchors = np.array(cfg["towers"]), np.array(cfg["anchors"])
    center = plan.vec("/cable_robot", "cabin_center")
    Rc = tilt_torsion_matrix(plan.num("/cable_robot", "cabin_tilt_azimuth"),
                             plan.num("/cable_robot", "cabin_tilt"))
    pts = center[:, None, :] + np.einsum("nij,kj->nki", Rc, anchors)
    L0 = plan.arr("/cable_robot", "cable_unstrained_lengths")
    d = towers[None] - pts
    l, h = np.hypot(d[..., 0], d[..., 1]), d[..., 2]
    w = cfg["cable_linear_density"] * cfg["gravity"]
    rope = catenary.solve_forces(l, h, L0, w, cfg["cable_ea"])
    e = d[..., :2] / l[..., None]
    forces = np.concatenate([rope.horizontal_force[..., None] * e,
                             rope.vertical_force[..., None]], axis=-1)
    # The centre of mass from the parts in config.json and the written A-B angles: cabin parts
    # turn with R_C about the anchor-plane centre, rotator parts with R_C R_AB about the A-B
    # centre (it moves with the A-B angles).
    theta_a, theta_b = plan.num("/ab_rotator", "theta_a"), plan.num("/ab_rotator", "theta_b")
    alpha = np.full(theta_a.shape, cfg["ab_alpha"])
    Rab = rot_z(alpha) @ rot_y(theta_a) @ rot_x(theta_b) @ rot_z(-alpha)
    moment = np.zeros_like(center)
    for part in cfg["masses"]:
        r = np.array(part["position"])
        if part["frame"] == "cabin":
            local = np.broadcast_to(r, center.shape)
        else:
            local = np.array(cfg["ab_offset"]) + np.einsum("nij,j->ni", Rab, r)
        moment += part["mass"] * (center + np.einsum("nij,nj->ni", Rc, local))
    assert cfg["cabin_mass"] == pytest.approx(sum(p["mass"] for p in cfg["masses"]))
    com = moment / cfg["cabin_mass"]
    wrench = statics.cabin_wrench(pts, com, forces, cfg["cabin_mass"], cfg["gravity"])
    err = statics.relative_wrench_error(wrench, pts, com, cfg["cabin_mass"], cfg["gravity"])
    assert np.max(err) < 1e-6
    T = plan.arr("/cable_robot", "cable_tensions")
    np.testing.assert_allclose(rope.cabin_tension, T, rtol=1e-6)
    assert cfg["tension_min"] <= T.min() and T.max() <= cfg["tension_max"]
    # Sag is not a rounding error at these spans: metres, and the rope is longer than the chord.
    assert plan.arr("/cable_robot", "cable_sags").max() > 1.0
    chords = plan.arr("/cable_robot", "cable_lengths")
    assert np.all(rope.arc_length > chords)
    assert np.all(plan.arr("/cable_robot", "tower_tensions") > T)


def test_tf_composes_to_the_feed(plan):
    tf = plan.topics["/tf"]
    assert plan.schemas["/tf"][0] == "foxglove.FrameTransform"
    by_time: dict = {}
    for t, m in tf:
        assert set(m) == {"timestamp", "parent_frame_id", "child_frame_id", "translation",
                          "rotation"}
        assert m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] == t
        by_time.setdefault(t, {})[(m["parent_frame_id"], m["child_frame_id"])] = m
    feed = dict(zip(plan.times("/feed").tolist(), plan.vec("/feed", "position")))
    assert len(by_time) == len(feed)   # 1 Hz plan: /tf on every sample

    def mat(q):
        x, y, z, w = q["x"], q["y"], q["z"], q["w"]
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    worst = 0.0
    for t, frames in by_time.items():
        R, p = np.eye(3), np.zeros(3)
        for link in (("site", "cabin"), ("cabin", "ab_rotator"), ("ab_rotator", "feed")):
            m = frames[link]
            p = p + R @ np.array([m["translation"][k] for k in "xyz"])
            R = R @ mat(m["rotation"])
        worst = max(worst, float(np.linalg.norm(p - feed[t])))
    assert worst < 1e-9
    assert "/scene" in plan.topics and plan.schemas["/scene"][0] == "foxglove.SceneUpdate"


def test_optimal_rule_keeps_the_slackest_rope_tighter(plan, tmp_path):
    text = (ROOT / "configs" / "fast.yaml").read_text()
    assert "  rule: optimal\n" in text            # the default
    cfg = tmp_path / "fraction.yaml"
    cfg.write_text(text.replace("  rule: optimal\n", "  rule: fraction\n"))
    mins = {}
    for name, line in (("optimal", None), ("fraction", f"config: {cfg}\n")):
        if line is None:
            d = plan            # the module's plan: the same request, the default config
        else:
            out = tmp_path / f"{name}.mcap"
            run_plan(request(tmp_path, line), out, None, None, None)
            d = read_plan(out)
        mins[name] = d.arr("/cable_robot", "cable_tensions").min()
        att = json.loads(d.attachments["config.json"].data)
        assert att["pose_distribution"]["rule"] == name
        assert ("pose_rule" in att) == (name == "optimal")
        assert math.degrees(d.num("/cable_robot", "cabin_tilt").max()) <= 15.0
    assert mins["optimal"] > mins["fraction"] + 2e3


def test_iers_table_named_in_the_config_and_overridden_by_the_flag(tmp_path):
    from fastplan_cli.input import iers
    fixture = Path(__file__).resolve().parent / "astrometry" / "data"
    text = (ROOT / "configs" / "fast.yaml").read_text()
    cfg = tmp_path / "iers.yaml"
    cfg.write_text(text.replace("  # iers_table: finals2000A.all",
                                f"  iers_table: {fixture / 'finals2000A_predicted.txt'}"))
    req = tmp_path / "r.yaml"
    req.write_text(f"version: 1\nconfig: {cfg}\nrate: 1 Hz\nobservations:\n  - name: crab\n"
                   "    mode: track\n    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
                   "    start: 2026-11-15T18:30:00Z\n    duration: 1 min\n")
    out = tmp_path / "p.mcap"
    run_plan(req, out, None, None, None)
    meta = read_plan(out).metadata["fastplan"]
    assert "finals2000A_predicted.txt" in meta["eop_source"]
    table = iers.load_finals2000a(fixture / "finals2000A_predicted.txt")
    first = read_plan(out).times("/feed")[0]
    want = table.orientation_at(int(first))
    assert abs(float(meta["dut1_s"]) - want.dut1_s) < 1e-4
    # --iers beats the config, and a table named there that does not cover the plan's dates
    # is refused (exit 2) with the range it covers; the plan is not written.
    out.unlink()
    leap = fixture / "finals2000A_leap2016.txt"
    with pytest.raises(RequestError) as exc:
        run_plan(req, out, None, None, leap)
    line, = [p.format() for p in exc.value.problems]
    assert line.startswith(f"error: {leap}: --iers: Earth orientation: MJD ")
    assert "is outside the IERS table" in line and "(2016-12-" in line
    assert not out.exists()
