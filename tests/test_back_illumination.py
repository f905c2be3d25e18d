"""Back-illumination (configs/fast.yaml feed_orientation): the interpolant of the table, the
written /feed axis against it, the pointing unchanged, and radial plans as before."""

import math
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.app import run_plan
from fastplan_cli.input.config import load_config
from fastplan_cli.mechanisms.chain import FeedOrientation
from planio import read_plan

DEG = math.pi / 180
TABLE = [(26.4, 0.0), (30.0, 15.0), (35.0, 21.0), (40.0, 26.0)]     # FAST's published values


@pytest.fixture(scope="module")
def orientation():
    o = load_config("fast").geometry.orientation
    assert o.name == "back_illumination"
    assert np.allclose(np.array(o.za) / DEG, [r[0] for r in TABLE])
    assert np.allclose(np.array(o.angle) / DEG, [r[1] for r in TABLE])
    return o


def test_the_interpolant_is_c2_through_the_table(orientation):
    za_k = np.array([r[0] for r in TABLE]) * DEG
    b, _, _ = orientation.illumination(za_k)
    np.testing.assert_allclose(b / DEG, [r[1] for r in TABLE], atol=1e-12)
    assert np.all(orientation.illumination(np.linspace(0, 26.4, 50) * DEG)[0] == 0.0)
    e = 1e-9
    for x in za_k:           # value, slope and curvature continuous at every knot
        (b0, b1, b2) = orientation.illumination(np.array([x - e, x + e]))
        assert abs(b0[0] - b0[1]) < 1e-7 and abs(b1[0] - b1[1]) < 1e-6
        assert abs(b2[0] - b2[1]) < 1e-4 * max(1.0, abs(b2[0]))
    za = np.linspace(20, 45, 5001) * DEG
    b, b1, b2 = orientation.illumination(za)
    h = za[1] - za[0]
    # the derivatives it reports are those of its values
    np.testing.assert_allclose(np.gradient(b, h)[1:-1], b1[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(b1, h)[2:-2], b2[2:-2], atol=2.0)   # of ~300
    assert np.all(np.diff(b) >= 0.0) and 0 <= b1.max() < 7.0     # rises, with bounded slope


def test_radial_and_a_hand_computed_axis():
    radial = FeedOrientation()
    s = np.array([[0.0, np.sin(0.6), np.cos(0.6)]])
    assert np.array_equal(radial.axis(s), s)
    o = FeedOrientation("back_illumination", (0.3, 0.5, 0.7), (0.0, 0.1, 0.2))
    b = o.illumination(np.array([0.6]))[0][0]
    # due north at za 0.6: the axis leans towards the vertical, to za 0.6 - beta
    want = np.array([0.0, np.sin(0.6 - b), np.cos(0.6 - b)])
    np.testing.assert_allclose(o.axis(s)[0], want, atol=1e-15)


@pytest.fixture(scope="module")
def drifts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("back")
    req = tmp / "r.yaml"
    # For a rigid cabin: the feed's axis while observing does not depend on how the switches
    # between the drifts are shaped (the ramp's own slowing: tests/test_ramp.py). Drifts at a
    # fixed (az, za) look the same at any hour: a quarter of an hour apart (the longest switch
    # takes 8 min), not an hour (11 000 samples to write and read back instead of 3000).
    req.write_text("version: 1\nvibration: off\nrate: 1 Hz\nobservations:\n" + "".join(
        f"  - name: za{za:g}\n    mode: drift\n    position: {{az: {az} deg, za: {za} deg}}\n"
        f"    start: 2026-12-13T12:{m}:00Z\n    duration: 1 min\n"
        for za, az, m in ((20, 30, "00"), (30, 0, "15"), (35, 120, "30"), (40, 250, "45"))))
    run_plan(req, tmp / "r.mcap", None, None, None)
    return tmp / "r.mcap"


def test_written_axis_against_the_table(drifts):
    drifts = read_plan(drifts)
    p = drifts.vec("/feed", "position")
    axis = drifts.vec("/feed", "axis")
    s = -p / np.linalg.norm(p, axis=1, keepdims=True)
    obs = np.array(drifts.column("/feed", "observation"))
    seg = np.array(drifts.column("/feed", "segment"))
    za = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])
    beta = np.arctan2(np.linalg.norm(np.cross(s, axis), axis=1), np.sum(s * axis, 1))
    axis_za = np.arctan2(np.hypot(axis[:, 0], axis[:, 1]), axis[:, 2])
    for name, want in (("za20", 0.0), ("za30", 15.0), ("za35", 21.0), ("za40", 26.0)):
        sel = (obs == name) & (seg == "observe")
        assert sel.sum() >= 50
        np.testing.assert_allclose(za[sel] / DEG, float(name[2:]), atol=1e-9)
        np.testing.assert_allclose(beta[sel] / DEG, want, atol=1e-9)
        # towards the vertical, in the pointing's vertical plane
        np.testing.assert_allclose((za[sel] - axis_za[sel]) / DEG, want, atol=1e-9)
        np.testing.assert_allclose(drifts.num("/feed", "illumination_angle")[sel] / DEG, want,
                                   atol=1e-9)
    # the reported zenith angle is the pointing's, not the axis's
    np.testing.assert_allclose(drifts.num("/feed", "zenith_angle"), za, atol=1e-12)


def test_info_reports_zenith_ranges_and_warns_beyond_full_gain(drifts):
    from fastplan_cli.output import reader
    from fastplan_cli.report.info import format_summary, summary
    drifts = reader.read_plan(drifts)
    z = summary(drifts)["zenith"]
    names = [e["name"] for e in z["observations"]]
    assert names == ["za20", "za30", "za35", "za40"]
    assert z["observations"][0]["max"] == pytest.approx(20 * DEG, abs=1e-9)
    assert len(z["warnings"]) == 3 and "za20" not in " ".join(z["warnings"])
    assert "26.4 deg" in z["warnings"][0] and "reduced" in z["warnings"][0]
    text = format_summary(summary(drifts))
    assert "zenith angle while observing" in text and "back-illumination up to 26.0000" in text
