"""Pose distribution: rule 'optimal' against 'fraction' over the focal cap (catenary tensions,
A-B range, fit quality) and the smoothness of the cabin's motion along switch paths."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.input.config import load_config
from fastplan_cli.mechanisms import chain, pose, statics
from fastplan_cli.mechanisms.rates import taylor_derivatives
from fastplan_cli.mechanisms.rotations import rotation_from_vector
from fastplan_cli.motion.profile import Profile, State

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def cfg():
    return load_config("fast")


@pytest.fixture(scope="module")
def model(cfg):
    rope = statics.Rope(cfg.cable_linear_density, cfg.cable_ea)
    return pose.TensionModel(cfg.geometry, cfg.masses, rope, cfg.tension_min,
                             cfg.tension_max, width=cfg.soft_min_width, g=cfg.gravity)


@pytest.fixture(scope="module")
def rule(cfg):
    """The default config's rule, the one plans use: built once per test run (the run's rule
    cache, tests/conftest.py) by ``config.build_optimal``, that is ``build_optimal_rule`` with
    the config's geometry, masses, ropes, working range, soft-min width, gravity, focal cap and
    tilt range (tests/test_rule_cache.py: the cached rule is the built one bit for bit)."""
    from fastplan_cli.input.config import pose_rule
    return pose_rule(cfg)


def cap_points(cfg, n=23, shift=0.37):
    """Feed positions on a Cartesian grid of the feed's (x, y) over the cap, offset from (and
    finer than) the build grid, plus the zenith."""
    rho = cfg.focal_surface_radius * np.sin(cfg.max_zenith_angle)
    t = np.linspace(-rho, rho, n) + shift
    x, y = (a.ravel() for a in np.meshgrid(t, t, indexing="ij"))
    keep = np.hypot(x, y) <= rho
    x, y = np.append(x[keep], 0.0), np.append(y[keep], 0.0)
    r = cfg.focal_surface_radius
    return np.stack([x, y, -np.sqrt(r * r - x * x - y * y)], axis=-1)


def test_fraction_rule_is_the_chain_default(cfg):
    p = cap_points(cfg, 9)
    frac = pose.FractionRule(cfg.geometry.cabin_fraction)
    np.testing.assert_allclose(frac.cabin_rotation(p), chain.inverse(p, cfg.geometry)
                               .cabin_rotation, atol=1e-15)
    np.testing.assert_allclose(rotation_from_vector(frac.rotation_vector(p)),
                               frac.cabin_rotation(p), atol=1e-14)


def test_optimal_keeps_tensions_healthier_than_fraction(cfg, model, rule):
    p = cap_points(cfg)
    T_opt = model.tensions(p, rule.rotation_vector(p))
    T_frac = model.tensions(p, pose.FractionRule(0.35).rotation_vector(p))
    assert np.all(np.isfinite(T_opt)) and np.all(np.isfinite(T_frac))
    # Worst smallest tension over the cap: about 139 kN against 102 kN.
    assert T_opt.min() >= T_frac.min() + 30e3
    assert T_opt.min() >= cfg.tension_min and T_opt.max() <= cfg.tension_max
    assert T_opt.min() > 135e3


@pytest.mark.parametrize("offset", [-10.0, 5.0])
def test_optimal_holds_off_the_focal_surface(cfg, model, rule, offset):
    """Switch lines from a start or park point run radially off the surface: 10 m above it
    the surface's tilts would leave 42 kN (fraction: 91 kN); the radial fit keeps 150 kN."""
    s = chain.feed_axis(cap_points(cfg, 15))
    p = -(cfg.focal_surface_radius + offset) * s
    T_opt = model.tensions(p, rule.rotation_vector(p))
    T_frac = model.tensions(p, pose.FractionRule(0.35).rotation_vector(p))
    assert T_opt.min() >= T_frac.min() + 10e3
    # Above the surface (park, switch lines) the working floor holds; 5 m below it the ropes
    # steepen and the slackest keeps about 106 kN, under the 120 kN floor (only a start from
    # a point below the surface goes there, and the sampled tension check would refuse it).
    floor = cfg.tension_min if offset < 0 else 100e3
    assert T_opt.min() >= floor and T_opt.max() <= cfg.tension_max
    assert np.max(np.linalg.norm(rule.rotation_vector(p), axis=-1)) <= cfg.cabin.range


def test_optimal_angles_stay_in_range(cfg, rule):
    p = cap_points(cfg)
    ps = chain.inverse(p, cfg.geometry, rule.cabin_rotation(p))
    assert np.max(np.abs(ps.theta_a)) <= cfg.ab_rotator.range
    assert np.max(np.abs(ps.theta_b)) <= cfg.ab_rotator.range
    assert np.max(ps.cabin_tilt) <= cfg.cabin.range
    # The rule's representation: a horizontal rotation vector (torsion 0) whose norm is the tilt.
    rv = rule.rotation_vector(p)
    assert np.max(np.abs(rv[:, 2])) == 0.0
    np.testing.assert_allclose(ps.cabin_tilt, np.linalg.norm(rv, axis=-1), atol=1e-12)
    # Zero tilt at the zenith, and the cabin tilts towards the feed.
    assert ps.cabin_tilt[-1] < 1e-12
    s = chain.feed_axis(p)
    assert np.all(np.einsum("ni,ni->n", ps.cabin_rotation[:, :, 2], s) >= s[:, 2] - 1e-12)
    # FAST: the cabin takes 0-14 deg, the A-B rotator 0-26.4 deg over the 40 deg cap.
    ab_tilt = np.arccos(np.clip(np.einsum("nij,ni->nj", ps.cabin_rotation, s)[:, 2], -1, 1))
    assert 13.5 * DEG < ps.cabin_tilt.max() < 15.0 * DEG
    assert 24.5 * DEG < ab_tilt.max() < 27.5 * DEG


def test_fit_reproduces_the_optimum(cfg, model, rule):
    rng = np.random.default_rng(5)
    za = cfg.max_zenith_angle * np.sqrt(rng.uniform(0, 1, 40))
    az = rng.uniform(0, 2 * np.pi, 40)
    s = np.stack([np.sin(za) * np.sin(az), np.sin(za) * np.cos(az), np.cos(za)], axis=-1)
    p = -cfg.focal_surface_radius * s
    cap = cfg.cabin.range - pose.TILT_HEADROOM
    best = pose.optimal_rotation_vectors(p, model, max_tilt=cap)
    fitted = model.evaluate(p, rule.rotation_vector(p))
    err = np.linalg.norm(fitted.rotation_vector - best.rotation_vector, axis=-1)
    assert np.max(err) < 0.3 * DEG
    # Over all build layers, including 8 m below the surface where the tilt cap binds widely.
    # over the whole build grid (2 deg beyond the cap, 12 m above and 8 m below the surface),
    # where the back-illumination ramp bends the optimum most
    assert rule.fit_error < 1.5 * DEG
    # The fit costs at most a few kN of the smallest tension. The optimum is a maximum of the
    # criterion, so where the fit keeps within the same tilt cap it never scores higher (but by
    # the optimiser's tolerance).
    loss = best.cabin_tension.min(axis=-1) - fitted.cabin_tension.min(axis=-1)
    assert np.max(loss) < 5e3
    inside = np.linalg.norm(fitted.rotation_vector, axis=-1) <= cap
    assert np.all(fitted.score[inside] <= best.score[inside] + 1.0)
    assert np.max(best.score - fitted.score) < 2e3


def test_rule_round_trips_and_is_deterministic(cfg, model, rule):
    again = pose.OptimalRule.from_dict(rule.to_dict())
    p = cap_points(cfg, 7)
    assert np.array_equal(again.cabin_rotation(p), rule.cabin_rotation(p))
    coarse = [pose.build_optimal_rule(cfg.geometry, cfg.masses, model.rope,
                                      cfg.tension_min, cfg.tension_max, grid=9, degree=4,
                                      radial_offsets=(-5.0, 0.0))
              for _ in range(2)]
    assert np.array_equal(coarse[0].g_coef, coarse[1].g_coef)
    assert np.array_equal(coarse[0].h_coef, coarse[1].h_coef)


def test_build_refuses_a_working_range_it_cannot_keep(cfg, model):
    with pytest.raises(statics.InfeasibleError, match="working range"):
        pose.build_optimal_rule(cfg.geometry, cfg.masses, model.rope,
                                150e3, cfg.tension_max, grid=9, degree=4,
                                radial_offsets=(0.0,))


def test_smooth_through_the_zenith(cfg, rule):
    """Finite differences across the zenith along x and y: the rotation vector is
    polynomial in s, so its second differences are tiny and symmetric steps agree."""
    r = cfg.focal_surface_radius
    h = np.array([-2.0, -1.0, 0.0, 1.0, 2.0]) * 1e-3   # m of feed displacement
    for e in (np.array([1.0, 0.0]), np.array([0.6, 0.8])):
        xy = h[:, None] * e
        p = np.concatenate([xy, -np.sqrt(r * r - np.sum(xy**2, -1))[:, None]], axis=1)
        rv = rule.rotation_vector(p)
        np.testing.assert_allclose(rv[2], 0.0, atol=1e-15)
        d1 = (rv[3] - rv[1]) / 2e-3
        d1_wide = (rv[4] - rv[0]) / 4e-3
        np.testing.assert_allclose(d1, d1_wide, atol=1e-9)


# ------------------------------------------------------------------------------------------
# Cabin rates along switch paths on the focal surface


def speed_profile(length, v_max, a_max, j_max):
    """Rest-to-rest jerk-limited profile along a path of ``length`` (m): triangular or
    trapezoidal acceleration up to ``v_max``, cruise, and the mirror image down."""
    t1 = a_max / j_max
    if v_max < a_max * t1:
        t1 = np.sqrt(v_max / j_max)
    a_peak = j_max * t1
    t2 = (v_max - a_peak * t1) / a_peak
    cruise = (length - v_max * (2 * t1 + t2)) / v_max
    assert cruise > 0
    return Profile.from_phases(State(0.0, 0.0, 0.0), [t1, t2, t1, cruise, t1, t2, t1],
                               [j_max, 0.0, -j_max, 0.0, -j_max, 0.0, j_max])


def great_circle(r, c, e, psi0, psi1, limits, dt=0.5):
    """Feed p, v, a, j (N, 3) along the great circle s = cos(psi) c + sin(psi) e of the focal
    surface, p = -r s, from psi0 to psi1 (rad) with a jerk-limited speed profile."""
    prof = speed_profile(r * (psi1 - psi0), *limits)
    smp = prof.at(np.arange(0.0, prof.duration, dt))
    psi = psi0 + smp.p / r
    d1, d2, d3 = (x[:, None] / r for x in (smp.v, smp.a, smp.j))
    f = np.cos(psi)[:, None] * c + np.sin(psi)[:, None] * e
    f1 = -np.sin(psi)[:, None] * c + np.cos(psi)[:, None] * e
    return (-r * f, -r * f1 * d1, -r * (-f * d1**2 + f1 * d2),
            -r * (-f1 * d1**3 - 3 * f * d1 * d2 + f1 * d3))


def _vee(M):
    return 0.5 * np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                           M[..., 1, 0] - M[..., 0, 1]], axis=-1)


def cabin_rates(cabin_rotation, p, v, a, j):
    """Largest |w|, |w'|, |w''| (rad/s, /s^2, /s^3) of the cabin (docs/design.md)."""
    R0, R1, R2, R3 = taylor_derivatives(cabin_rotation, p, v, a, j, h=1.0)
    Rt = np.swapaxes(R0, -1, -2)
    w = _vee(R1 @ Rt)
    w1 = _vee(R2 @ Rt)
    w2 = _vee(R3 @ Rt + R2 @ np.swapaxes(R1, -1, -2))
    return [float(np.max(np.linalg.norm(x, axis=-1))) for x in (w, w1, w2)]


def switch_paths(cfg):
    """Great circles over the zenith (40 deg either side) and near the cap edge (closest
    approach 35 deg, out to 39.7 deg), at several azimuths."""
    zenith = np.array([0.0, 0.0, 1.0])
    out = []
    for az in np.deg2rad([0.0, 30.0, 90.0]):
        e = np.array([np.sin(az), np.cos(az), 0.0])
        out.append((zenith, e, cfg.max_zenith_angle))
    for az in np.deg2rad([0.0, 30.0, 60.0, 90.0]):
        c = np.array([np.sin(35 * DEG) * np.sin(az), np.sin(35 * DEG) * np.cos(az),
                      np.cos(35 * DEG)])
        out.append((c, np.array([np.cos(az), -np.sin(az), 0.0]), 20 * DEG))
    return out


def test_cabin_rates_on_switches_respect_the_cabin_limits(cfg, rule):
    sw = cfg.feed_limits["switch"]
    lim = cfg.cabin.limits
    assert sw.speed == pytest.approx(0.4)
    worst = np.zeros(3)
    for c, e, half in switch_paths(cfg):
        p, v, a, j = great_circle(cfg.focal_surface_radius, c, e, -half, half,
                                  (sw.speed, sw.acceleration, sw.jerk))
        za = np.arccos(-p[:, 2] / cfg.focal_surface_radius)
        assert np.max(za) <= cfg.max_zenith_angle + 1e-12
        worst = np.maximum(worst, cabin_rates(rule.cabin_rotation, p, v, a, j))
    # Measured: 0.071 deg/s, 0.0033 deg/s^2, 0.00065 deg/s^3 (limits 0.1, 0.01, 0.002); the
    # rate reaches its limit at about 0.56 m/s (the fraction rule at about 0.76 m/s).
    assert worst[0] <= 0.8 * lim.speed
    assert worst[1] <= 0.5 * lim.acceleration
    assert worst[2] <= 0.5 * lim.jerk


def test_script_pose_curve_runs_quickly():
    script = Path(__file__).resolve().parents[2] / "scripts" / "pose_curve.py"
    out = subprocess.run([sys.executable, str(script), "--quick"], capture_output=True,
                         text=True, check=True).stdout
    rows = [r.split("|") for r in out.splitlines()
            if r.split() and r.split()[0].replace(".", "").isdigit()]
    assert len(rows) == 6
    zenith = rows[0]
    assert float(zenith[0].split()[0]) == 0.0
    # At the zenith both rules leave the cabin level with all six cables at 157.1 kN.
    assert [float(x) for x in zenith[1].split()[:2]] == [0.0, 157.1]
    assert [float(x) for x in zenith[2].split()[:2]] == [0.0, 157.1]
