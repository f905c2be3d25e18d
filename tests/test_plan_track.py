"""The spine end to end on the bundled example: the MCAP contract, kinematic closure, finite
differences against reported rates, astrometry against ERFA's full transform, determinism."""

import json
import math
from pathlib import Path

import erfa
import jsonschema
import numpy as np
import pytest

from fastplan_cli.app import run_plan
from fastplan_cli.mechanisms import chain
from fastplan_cli.mechanisms.rotations import angle_between, tilt_torsion_matrix
from planio import read_plan

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "requests" / "crab-track.yaml"
START = 1797177600 * 10**9


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "crab.mcap"
    run_plan(EXAMPLE, out, None, None, None)
    return out


@pytest.fixture(scope="module")
def plan(plan_file):
    return read_plan(plan_file)


def geometry_from(cfg):
    return chain.Geometry(np.array(cfg["towers"]), np.array(cfg["anchors"]),
                          np.array(cfg["ab_offset"]), np.array(cfg["feed_offset"]),
                          cfg["ab_alpha"], cfg["pose_distribution"]["fraction"])


def test_topics_schemas_and_grid(plan):
    assert set(plan.topics) == {"/feed", "/cable_robot", "/ab_rotator", "/multibeam",
                                "/segments", "/tf", "/beams", "/telescope", "/feed_path",
                                "/log", "/vibration"}
    names = {t: s[0] for t, s in plan.schemas.items()}
    assert names == {"/feed": "fastplan.FeedSetpoint", "/cable_robot":
                     "fastplan.CableRobotSetpoint", "/ab_rotator": "fastplan.ABRotatorSetpoint",
                     "/multibeam": "fastplan.MultibeamSetpoint", "/segments": "fastplan.Segment",
                     "/tf": "foxglove.FrameTransform", "/beams": "fastplan.Beams",
                     "/telescope": "foxglove.SceneUpdate", "/feed_path": "foxglove.SceneUpdate",
                     "/log": "foxglove.Log", "/vibration": "fastplan.Vibration"}
    for topic, (name, encoding, schema) in plan.schemas.items():
        assert encoding == "jsonschema" and plan.encodings[topic] == "json"
        jsonschema.Draft202012Validator.check_schema(schema)
        validator = jsonschema.Draft202012Validator(schema)
        msgs = plan.topics[topic]
        for _, m in msgs[:: max(1, len(msgs) // 200)] + msgs[-1:]:
            validator.validate(m)
    assert plan.publish_equal_log
    segs = [m for _, m in plan.topics["/segments"]]
    assert [s["kind"] for s in segs] == ["switch_line", "switch_focal", "hold", "start",
                                         "observe", "termination", "hold"]
    assert all(a["end_ns"] == b["start_ns"] for a, b in zip(segs, segs[1:]))
    assert [t for t, _ in plan.topics["/segments"]] == [s["start_ns"] for s in segs]
    obs = segs[4]
    end = START + 1200 * 10**9
    assert obs == {"kind": "observe", "observation": "crab", "label": None, "row": None,
                   "start_ns": START, "end_ns": end, "duration_s": 1200.0,
                   "start_time": {"sec": START // 10**9, "nsec": START % 10**9},
                   "end_time": {"sec": end // 10**9, "nsec": end % 10**9}}
    # Each time also as Foxglove's {sec, nsec}, which JavaScript reads exactly.
    for s in segs:
        for k in ("start", "end"):
            assert s[f"{k}_time"]["sec"] * 10**9 + s[f"{k}_time"]["nsec"] == s[f"{k}_ns"]
            assert 0 <= s[f"{k}_time"]["nsec"] < 10**9
    for topic in ("/feed", "/cable_robot", "/ab_rotator", "/multibeam"):
        t = plan.times(topic)
        # The plan starts on a grid instant; its last sample is the last one inside it.
        assert t[0] == segs[0]["start_ns"] and t[0] % 100_000_000 == 0
        assert t[-1] == segs[-1]["end_ns"] and t[-1] % 100_000_000 == 0
        assert np.all(np.diff(t) == 100_000_000)
    # A sample on a segment boundary belongs to the later segment.
    t = plan.times("/feed")
    kinds = plan.column("/feed", "segment")
    assert kinds[int(np.searchsorted(t, START))] == "observe"
    assert kinds[int(np.searchsorted(t, START)) - 1] == "start"


def test_metadata_and_attachments(plan):
    meta = plan.metadata["fastplan"]
    for key in ("format_version", "version", "request_sha256", "config_sha256", "dut1_s",
                "polar_motion_x_arcsec", "polar_motion_y_arcsec", "eop_source", "refraction",
                "pressure_hpa", "temperature_c", "humidity", "rate_hz", "numpy_version",
                "pyerfa_version", "mcap_version"):
        assert key in meta, key
    assert meta["format_version"] == "1" and meta["refraction"] == "on"
    assert meta["pressure_hpa"] == "887.0" and meta["rate_hz"] == "10.0"
    req = plan.attachments["request.yaml"]
    assert req.data == EXAMPLE.read_bytes()
    first = plan.times("/feed")[0]
    assert req.create_time == req.log_time == first
    import hashlib
    assert meta["request_sha256"] == hashlib.sha256(req.data).hexdigest()
    cfg = json.loads(plan.attachments["config.json"].data)
    for key in ("site", "focal_surface_radius", "max_zenith_angle", "towers", "anchors",
                "ab_offset", "feed_offset", "ab_alpha", "limits"):
        assert key in cfg
    assert set(cfg["site"]) == {"longitude", "latitude", "height"}
    assert np.array(cfg["towers"]).shape == (6, 3)


def test_forward_kinematics_closes_on_the_output(plan):
    cfg = json.loads(plan.attachments["config.json"].data)
    g = geometry_from(cfg)
    feed = plan.vec("/feed", "position")
    axis = plan.vec("/feed", "axis")
    center = plan.vec("/cable_robot", "cabin_center")
    phi, theta = plan.num("/cable_robot", "cabin_tilt_azimuth"), \
        plan.num("/cable_robot", "cabin_tilt")
    ta, tb = plan.num("/ab_rotator", "theta_a"), plan.num("/ab_rotator", "theta_b")
    p2, s2 = chain.forward(center, phi, theta, ta, tb, g)
    assert np.max(np.linalg.norm(p2 - feed, axis=1)) < 1e-9
    assert np.max(angle_between(s2, axis)) < 1e-12
    Rc = tilt_torsion_matrix(phi, theta)
    control = center + Rc @ g.ab_offset
    assert np.max(np.abs(control - plan.vec("/cable_robot", "control_point"))) < 1e-9
    anchors = center[:, None, :] + np.einsum("nij,kj->nki", Rc, g.anchors)
    chords = np.linalg.norm(g.towers[None] - anchors, axis=-1)
    assert np.max(np.abs(chords - plan.arr("/cable_robot", "cable_lengths"))) < 1e-9
    # The feed sits on the focal surface except on switch lines, looking along the radial
    # direction.
    r = np.linalg.norm(feed, axis=1)
    on_surface = np.array(plan.column("/feed", "segment")) != "switch_line"
    assert np.max(np.abs(r[on_surface] - cfg["focal_surface_radius"])) < 1e-9
    assert np.max(angle_between(-feed, axis)) < 1e-12
    assert np.max(plan.num("/feed", "zenith_angle")) <= cfg["max_zenith_angle"]


def central(x, dt):
    return (x[2:] - x[:-2]) / (2 * dt)


def observing(plan):
    """Indices of /feed samples strictly inside the observe segment."""
    kinds = np.array(plan.column("/feed", "segment"))
    idx = np.nonzero(kinds == "observe")[0]
    return idx[1:-1]


def test_finite_differences_match_reported_rates(plan):
    dt = 0.1
    sel = observing(plan)
    win = slice(sel[0] - 1, sel[-1] + 2)
    p, v, a = (plan.vec("/feed", k)[win] for k in ("position", "velocity", "acceleration"))
    # Central differences err by h^2/6 times the next derivative: far below these bounds.
    assert np.max(np.abs(central(p, dt) - v[1:-1])) < 1e-9
    assert np.max(np.abs(central(v, dt) - a[1:-1])) < 1e-11
    L, Ld, Ldd = (plan.arr("/cable_robot", k)[win] for k in ("cable_lengths", "cable_rates",
                                                               "cable_accels"))
    assert np.max(np.abs(central(L, dt) - Ld[1:-1])) < 1e-9
    # The Taylor stencil's 0.05 s step (mechanisms/rates.py) rounds the second derivative of
    # 300 m chords to a few 1e-10 m/s^2.
    assert np.max(np.abs(central(Ld, dt) - Ldd[1:-1])) < 1e-9
    for ang, rate, acc in (("theta_a", "rate_a", "accel_a"), ("theta_b", "rate_b", "accel_b")):
        th, w, al = (plan.num("/ab_rotator", k)[win] for k in (ang, rate, acc))
        assert np.max(np.abs(central(th, dt) - w[1:-1])) < 1e-11
        assert np.max(np.abs(central(w, dt) - al[1:-1])) < 1e-12
    # Sidereal tracking: about 11 mm/s for the Crab near its transit.
    speed = np.linalg.norm(v, axis=1)
    assert 0.009 < speed.min() and speed.max() < 0.0125
    # Elsewhere the jerk of the profiles jumps between phases (by up to 2 x 10 mm/s^3), so a
    # central difference over a step h errs by up to about h^2 |dj| / 6 in velocity and
    # h |dj| / 4 in acceleration.
    p, v, a = (plan.vec("/feed", k) for k in ("position", "velocity", "acceleration"))
    assert np.max(np.abs(central(p, dt) - v[1:-1])) < 0.1**2 * 0.02 / 6 * 1.01
    assert np.max(np.abs(central(v, dt) - a[1:-1])) < 0.1 * 0.02 / 4


def test_pointing_against_erfa_full_transform(plan):
    """The feed axis points where ERFA's per-sample atco13 says the Crab is."""
    meta = plan.metadata["fastplan"]
    cfg = json.loads(plan.attachments["config.json"].data)
    sel = observing(plan)[::600]
    t = plan.times("/feed")[sel]
    axis = plan.vec("/feed", "axis")[sel]
    ra, dec = plan.num("/feed", "ra")[sel[0]], plan.num("/feed", "dec")[sel[0]]
    jd = 2440587.5 + (t // 10**9) / 86400.0
    frac = (t % 10**9) / 1e9 / 86400.0
    site = cfg["site"]
    aob, zob, *_ = erfa.atco13(ra, dec, 0, 0, 0, 0, jd, frac, float(meta["dut1_s"]),
                               site["longitude"], site["latitude"], site["height"],
                               math.radians(float(meta["polar_motion_x_arcsec"]) / 3600),
                               math.radians(float(meta["polar_motion_y_arcsec"]) / 3600),
                               float(meta["pressure_hpa"]), float(meta["temperature_c"]),
                               float(meta["humidity"]), 210000.0)
    s = np.stack([np.sin(zob) * np.sin(aob), np.sin(zob) * np.cos(aob), np.cos(zob)], axis=1)
    sep_arcsec = np.degrees(angle_between(s, axis)) * 3600
    assert sep_arcsec.max() < 0.05


def test_deterministic_bytes(plan_file, tmp_path):
    again = tmp_path / "again.mcap"
    run_plan(EXAMPLE, again, None, None, None)
    assert again.read_bytes() == plan_file.read_bytes()
