"""Cabin equilibrium with straight and with catenary cables over the focal cap."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fastplan_cli.mechanisms import catenary as cat
from fastplan_cli.mechanisms import chain, statics

R_FOCAL = 162.15
MASS = 30091.8  # kg


def geometry(k=0.35):
    ang = np.deg2rad([30, 90, 150, 210, 270, 330])
    towers = np.stack([300 * np.cos(ang), 300 * np.sin(ang), np.full(6, -30.0)], axis=1)
    a_ang = np.deg2rad([60, 60, 180, 180, 300, 300])
    anchors = np.stack([6.5 * np.cos(a_ang), 6.5 * np.sin(a_ang), np.zeros(6)], axis=1)
    return chain.Geometry(towers=towers, anchors=anchors, ab_offset=np.array([0, 0, -1.5]),
                          feed_offset=np.array([0.0, 0.0, -3.0]), ab_alpha=0.0,
                          cabin_fraction=k)


def directions(za, az):
    za, az = np.broadcast_arrays(za, az)
    return np.stack([np.sin(za) * np.sin(az), np.sin(za) * np.cos(az), np.cos(za)], axis=-1)


def random_cap(n, seed=1, max_za_deg=40.0):
    rng = np.random.default_rng(seed)
    za = np.deg2rad(max_za_deg) * np.sqrt(rng.uniform(0, 1, n))
    return directions(za, rng.uniform(0, 2 * np.pi, n))


def cabin(s, g=None, com_offset=(0.0, 0.0, 0.0)):
    g = g or geometry()
    pose = chain.inverse(-R_FOCAL * s, g)
    com = statics.center_of_mass(pose.cabin_center, pose.cabin_rotation, np.array(com_offset))
    return pose, com, g


def test_center_of_mass_turns_with_the_cabin():
    s = random_cap(50)
    pose, com, _ = cabin(s, com_offset=(0.0, 0.0, -2.0))
    np.testing.assert_allclose(com, pose.cabin_center - 2.0 * pose.cabin_rotation[:, :, 2],
                               atol=1e-12)


def test_straight_tensions_at_the_zenith_are_equal():
    pose, com, g = cabin(np.array([[0.0, 0.0, 1.0]]))
    T = statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)
    u_z = (g.towers[0, 2] - pose.anchor_points[0, 0, 2]) / pose.cable_lengths[0, 0]
    np.testing.assert_allclose(T, MASS * statics.G_STANDARD / (6 * u_z), rtol=1e-12)


@pytest.mark.parametrize("com_offset", [(0.0, 0.0, 0.0), (0.1, -0.05, -1.0)])
def test_straight_tensions_balance_the_cabin(com_offset):
    s = random_cap(3000)
    pose, com, g = cabin(s, com_offset=com_offset)
    T = statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)
    u = (g.towers[None] - pose.anchor_points) / pose.cable_lengths[..., None]
    wrench = statics.cabin_wrench(pose.anchor_points, com, T[..., None] * u, MASS)
    err = statics.relative_wrench_error(wrench, pose.anchor_points, com, MASS)
    assert np.max(err) < 1e-12
    assert np.all(T > 0)


@pytest.mark.parametrize("com_offset", [(0.0, 0.0, 0.0), (0.1, -0.05, -1.0)])
def test_catenary_tensions_balance_the_cabin(com_offset):
    """The balance is re-checked from the unstrained lengths alone: each rope's end forces are
    found again by the single-rope solver, then summed on the cabin."""
    s = random_cap(3000, seed=2)
    pose, com, g = cabin(s, com_offset=com_offset)
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)
    assert np.max(res.residual) < 1e-9
    d = g.towers[None] - pose.anchor_points
    l, h = np.hypot(d[..., 0], d[..., 1]), d[..., 2]
    rope = statics.Rope()
    again = cat.solve_forces(l, h, res.unstrained_length, rope.mass_per_length *
                             statics.G_STANDARD, rope.stiffness)
    e = np.concatenate([d[..., :2] / l[..., None], np.zeros_like(l)[..., None]], axis=-1)
    forces = again.horizontal_force[..., None] * e
    forces[..., 2] += again.vertical_force
    wrench = statics.cabin_wrench(pose.anchor_points, com, forces, MASS)
    assert np.max(statics.relative_wrench_error(wrench, pose.anchor_points, com, MASS)) < 1e-6
    np.testing.assert_allclose(again.cabin_tension, res.cabin_tension, rtol=1e-7)
    np.testing.assert_allclose(res.chord_length, pose.cable_lengths, rtol=1e-14)
    assert np.all(res.tower_tension > res.cabin_tension)
    assert np.all(res.arc_length > res.chord_length)


def test_weightless_ropes_give_the_straight_tensions():
    s = random_cap(500, seed=3)
    pose, com, g = cabin(s)
    T = statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)
    rope = statics.Rope(mass_per_length=0.0, stiffness=1e8)
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS, rope)
    np.testing.assert_allclose(res.cabin_tension, T, rtol=1e-10)
    np.testing.assert_allclose(res.tower_tension, T, rtol=1e-10)
    np.testing.assert_allclose(
        res.unstrained_length,
        statics.straight_unstrained_length(pose.cable_lengths, T, rope.stiffness), rtol=1e-12)
    assert np.max(res.sag) < 1e-9


def test_light_ropes_converge_to_the_straight_tensions():
    """Tension differences shrink linearly with the rope mass."""
    s = random_cap(200, seed=4)
    pose, com, g = cabin(s)
    T = statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)
    diffs = []
    for mu in (1e-2, 1e-1, 1.0):
        res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS,
                                       statics.Rope(mass_per_length=mu))
        diffs.append(np.max(np.abs(res.cabin_tension - T) / T))
    assert diffs[0] < 1e-3
    np.testing.assert_allclose(diffs[1] / diffs[0], 10.0, rtol=0.05)
    np.testing.assert_allclose(diffs[2] / diffs[1], 10.0, rtol=0.05)


def test_zenith_is_symmetric():
    pose, com, g = cabin(np.array([[0.0, 0.0, 1.0]]))
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)
    for a in (res.cabin_tension, res.tower_tension, res.sag, res.unstrained_length):
        np.testing.assert_allclose(a, a[0, 0], rtol=1e-10)
    # Vertical balance: the six ropes carry the cabin; the towers carry cabin plus ropes.
    w = statics.Rope().mass_per_length * statics.G_STANDARD
    assert np.sum(res.vertical_force) == pytest.approx(MASS * statics.G_STANDARD, rel=1e-12)
    assert np.sum(res.catenary.tower_vertical_force) == pytest.approx(
        MASS * statics.G_STANDARD + w * np.sum(res.unstrained_length), rel=1e-12)


def test_newton_converges_over_the_cap_in_a_few_iterations():
    s = random_cap(20000, seed=5)
    s = np.vstack([s, [[0.0, 0.0, 1.0]], directions(np.deg2rad(40.0),
                                                    np.deg2rad(np.arange(0, 360, 5.0)))])
    pose, com, g = cabin(s)
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)
    assert np.max(res.iterations) <= 6
    assert np.max(res.residual) < 1e-9


def test_warm_start_from_a_neighbouring_sample():
    """Along a path, the previous sample's ropes are a better start than straight cables."""
    za = np.deg2rad(np.linspace(0.0, 40.0, 401))
    pose, com, g = cabin(directions(za, np.full_like(za, 0.3)))
    cold = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)
    c = cold.catenary
    prev = cat.Catenary(*(np.roll(x, 1, axis=0) for x in (
        c.horizontal_force, c.vertical_force, c.unstrained_length, c.weight, c.stiffness,
        c.iterations)))
    warm = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS, initial=prev)
    assert np.max(warm.iterations[1:]) < np.min(cold.iterations)
    np.testing.assert_allclose(warm.unstrained_length, cold.unstrained_length, rtol=1e-10)


@settings(max_examples=200, deadline=None)
@given(za_deg=st.floats(0.0, 40.0), az_deg=st.floats(0.0, 360.0), k=st.floats(0.3, 0.38),
       mu=st.floats(2.0, 15.0), log_ea=st.floats(7.3, 9.0), com_z=st.floats(-1.0, 0.5))
def test_newton_converges_for_any_cap_point_and_rope(za_deg, az_deg, k, mu, log_ea, com_z):
    s = directions(np.deg2rad([za_deg]), np.deg2rad([az_deg]))
    pose, com, g = cabin(s, geometry(k), com_offset=(0.0, 0.0, com_z))
    rope = statics.Rope(mass_per_length=mu, stiffness=10.0**log_ea)
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS, rope)
    assert res.residual[0] < 1e-9
    assert res.iterations[0] <= 8


def test_a_rope_hanging_in_a_loop_is_reported():
    """Too much cabin tilt (k = 0.5) at 40 deg due north: straight cables would push; the
    catenary equations have a solution only with a rope hanging below the cabin."""
    pose, com, g = cabin(directions(np.deg2rad([40.0]), 0.0), geometry(0.5))
    assert np.min(statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)) < 0
    with pytest.raises(statics.InfeasibleError, match="below its cabin anchor"):
        statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)
    res = statics.catenary_statics(pose.anchor_points, g.towers, com, MASS, max_dip=None)
    assert np.max(res.sag) > 500.0 and np.max(res.catenary.dip) > 100.0


def test_a_cable_that_must_push_is_reported():
    """Centre of mass far above the anchors: the cabin would topple; straight statics show a
    negative tension and the catenary balance refuses."""
    pose, com, g = cabin(directions(np.deg2rad([40.0]), np.deg2rad([0.0])), geometry(0.0),
                         com_offset=(0.0, 0.0, 60.0))
    T = statics.straight_tensions(pose.anchor_points, g.towers, com, MASS)
    assert np.min(T) < 0
    with pytest.raises(statics.InfeasibleError):
        statics.catenary_statics(pose.anchor_points, g.towers, com, MASS)


def test_sag_table_script_runs_quickly():
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "sag_table.py"
    out = subprocess.run([sys.executable, str(script), "--quick"], capture_output=True,
                         text=True, check=True).stdout
    rows = [r for r in out.splitlines() if r[:4].strip().isdigit()]
    assert len(rows) == 3
    zenith = rows[0].split("|")
    # The script uses the bundled config, local gravity 9.7866 m/s^2 included (123.6 and
    # 157.1 kN at standard gravity).
    assert [float(x) for x in zenith[1].split()] == [123.4, 123.4]  # straight, kN
    assert [float(x) for x in zenith[2].split()] == [156.8, 156.8]  # catenary at the cabin, kN


def test_center_of_mass_moves_with_the_ab_angles_as_the_parts_say():
    # Hand computation: 20 t of cabin 1 m above the anchor plane, 10 t on the rotator 2 m below
    # the A-B centre (itself 1.5 m below the anchor plane); A-B tilted 20 deg about y, the
    # cabin tilted 10 deg about x and displaced.
    parts = (statics.Part("cabin", 20000.0, (0.0, 0.0, 1.0), "cabin"),
             statics.Part("hub", 4000.0, (0.0, 0.0, 0.0), "rotator"),
             statics.Part("receiver", 6000.0, (0.0, 0.0, -2.0), "rotator"))
    masses = statics.MassModel(parts, (0.0, 0.0, -1.5))
    assert masses.total == 30000.0
    a, c = np.deg2rad(20.0), np.deg2rad(10.0)
    Rab = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Rc = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    center = np.array([3.0, -4.0, -150.0])
    receiver_local = np.array([0.0, 0.0, -1.5]) + np.array([-2 * np.sin(a), 0.0, -2 * np.cos(a)])
    local = (20000 * np.array([0, 0, 1.0]) + 4000 * np.array([0, 0, -1.5])
             + 6000 * receiver_local) / 30000
    want = center + Rc @ local
    got = masses.center_of_mass(center[None], Rc[None], Rab[None])[0]
    np.testing.assert_allclose(got, want, atol=1e-12)
    # Level rotator: the whole centre of mass on the axis; tilted, it swings by
    # 6000 * 2 sin(20 deg) / 30000 = 0.137 m opposite the tilt.
    level = masses.center_of_mass(center[None], np.eye(3)[None], np.eye(3)[None])[0]
    tilted = masses.center_of_mass(center[None], np.eye(3)[None], Rab[None])[0]
    assert tilted[0] - level[0] == pytest.approx(-6000 * 2 * np.sin(a) / 30000, abs=1e-12)
    assert tilted[2] - level[2] == pytest.approx(6000 * 2 * (1 - np.cos(a)) / 30000, abs=1e-12)


def test_the_catenary_balance_holds_with_the_moving_center_of_mass():
    from fastplan_cli.input.config import load_config
    cfg = load_config("fast")
    s = random_cap(40, seed=4)
    pose = chain.inverse(-R_FOCAL * s, cfg.geometry)
    com = cfg.masses.center_of_mass(pose.cabin_center, pose.cabin_rotation, pose.ab_rotation)
    fixed = statics.center_of_mass(pose.cabin_center, pose.cabin_rotation,
                                   cfg.masses.offsets()[0] + cfg.masses.offsets()[1])
    assert np.max(np.linalg.norm(com - fixed, axis=1)) > 0.05    # it does move
    res = statics.catenary_statics(pose.anchor_points, cfg.geometry.towers, com, cfg.cabin_mass,
                                   statics.Rope(cfg.cable_linear_density, cfg.cable_ea),
                                   cfg.gravity)
    wrench = statics.cabin_wrench(pose.anchor_points, com, res.cabin_forces, cfg.cabin_mass,
                                  cfg.gravity)
    err = statics.relative_wrench_error(wrench, pose.anchor_points, com, cfg.cabin_mass,
                                        cfg.gravity)
    assert np.max(err) < 1e-6


def test_soft_min_lies_within_w_log_n_below_the_minimum():
    rng = np.random.default_rng(7)
    x = rng.uniform(1e4, 2e5, size=(200, 6))
    for w in (10.0, 5e3, 2e4):
        s = statics.soft_min(x, w)
        assert np.all(s <= x.min(axis=-1))
        assert np.all(s >= x.min(axis=-1) - w * np.log(6) * (1 + 1e-12))
    # Six equal tensions: exactly w log 6 below; a NaN anywhere makes the row NaN.
    assert statics.soft_min(np.full((1, 6), 1e5), 1e3)[0] == pytest.approx(1e5 - 1e3 * np.log(6))
    x[3, 2] = np.nan
    s = statics.soft_min(x, 5e3)
    assert np.isnan(s[3]) and np.all(np.isfinite(np.delete(s, 3)))
