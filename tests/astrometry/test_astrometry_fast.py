"""The fast observed path against ERFA's full per-sample transforms (atco13, atoc13)."""

from __future__ import annotations

import math

import erfa
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astro_reference import (ATMOSPHERE, DATES_NS, EOP, FAST_SITE, atco13, erfa_args,
                             radec_separation, separation)
from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import NS

MAS = 1e-3 * A.ARCSEC
LAT_DEG = math.degrees(FAST_SITE.latitude)
HOUR_NS = 3600 * NS
DAY_NS = 24 * HOUR_NS


def transit_ra(t_ns: int) -> float:
    """Roughly the RA on the meridian at t_ns (ERA + longitude; good to a degree)."""
    u1, u2 = A.utc_jd(np.int64(t_ns))
    return float(np.mod(erfa.era00(u1, u2) + FAST_SITE.longitude, 2 * math.pi))


def targets_at(t_ns: int) -> list[A.Target]:
    """Targets crossing the meridian near t_ns: near the zenith, at the 40 deg limit north and
    south, and one with space motion."""
    ra = transit_ra(t_ns)
    return [
        A.Target(ra, math.radians(LAT_DEG + 0.0005)),  # passes 2 arcsec from the zenith
        A.Target(ra + 0.01, math.radians(25.6)),
        A.Target(ra - 0.02, math.radians(LAT_DEG - 39.9)),
        A.Target(ra + 0.03, math.radians(LAT_DEG + 39.9), 5e-8, -3e-8, 0.3, -40.0),
    ]


@pytest.mark.parametrize("t0_ns", DATES_NS)
@pytest.mark.parametrize("atmosphere", [ATMOSPHERE, None], ids=["refraction", "vacuum"])
@pytest.mark.parametrize("span_ns, n", [(HOUR_NS, 901), (DAY_NS, 721)], ids=["1h", "24h"])
def test_fast_path_matches_atco13(t0_ns, atmosphere, span_ns, n):
    t = t0_ns - span_ns // 2 + np.linspace(0, span_ns, n).round().astype(np.int64)
    for target in targets_at(t0_ns):
        az, zd = A.observed(target, t, FAST_SITE, EOP, atmosphere)
        az_ref, zd_ref = atco13(target, t, atmosphere=atmosphere)
        sep = separation(az, zd, az_ref, zd_ref)
        # Requirement 0.05 arcsec; the design gives about 0.05 mas (second-order aberration).
        assert sep.max() < 1 * MAS, (target, sep.max() / A.ARCSEC)
        if span_ns == HOUR_NS:
            assert zd.min() < math.radians(40.5)  # the span really is near transit


def test_fast_path_at_10_hz_for_an_hour():
    """The benchmark's case: N = 36000 samples, 1 h at 10 Hz, within 0.05 arcsec of atco13."""
    t0 = DATES_NS[0]
    t = t0 + np.arange(36000, dtype=np.int64) * (NS // 10)
    target = targets_at(t0)[0]
    az, zd = A.observed(target, t, FAST_SITE, EOP, ATMOSPHERE)
    every = slice(None, None, 10)  # atco13 on every tenth sample keeps the test quick
    sep = separation(az[every], zd[every], *atco13(target, t[every]))
    assert sep.max() < 0.05 * A.ARCSEC


def test_track_direction_matches_az_zd():
    t0 = DATES_NS[1]
    t = t0 + np.arange(0, 3600, 7, dtype=np.int64) * NS
    target = targets_at(t0)[1]
    track = A.prepare_track(target, int(t[0]), int(t[-1]), FAST_SITE, EOP, ATMOSPHERE)
    s = track.direction(t)
    az, zd = track.observed(t)
    np.testing.assert_allclose(s, A.direction(az, zd), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(s, axis=0), 1.0, atol=1e-15)


def test_track_refuses_instants_outside_its_span():
    t0 = DATES_NS[0]
    track = A.prepare_track(targets_at(t0)[1], t0, t0 + HOUR_NS, FAST_SITE, EOP, None)
    with pytest.raises(ValueError, match="outside the prepared span"):
        track.observed(np.array([t0 - 1]))


def test_overlapping_tracks_agree():
    """One global series per span: two tracks over different spans give the same place."""
    t0 = DATES_NS[2]
    target = targets_at(t0)[2]
    t = t0 + np.arange(0, 3600, 1, dtype=np.int64) * NS
    a = A.prepare_track(target, t0 - HOUR_NS, t0 + HOUR_NS, FAST_SITE, EOP, ATMOSPHERE)
    b = A.prepare_track(target, t0, t0 + 6 * HOUR_NS, FAST_SITE, EOP, ATMOSPHERE)
    assert np.abs(a.direction(t) - b.direction(t)).max() < 1e-12


def _central_derivatives(s: np.ndarray, h: float):
    """First, second and third central differences of samples spaced h s (along the last
    axis), at the interior points 2..n-3."""
    v = (s[..., 3:-1] - s[..., 1:-3]) / (2 * h)
    a = (s[..., 3:-1] - 2 * s[..., 2:-2] + s[..., 1:-3]) / h**2
    j = (s[..., 4:] - 2 * s[..., 3:-1] + 2 * s[..., 1:-3] - s[..., :-4]) / (2 * h**3)
    return v, a, j


@pytest.mark.parametrize("which", [0, 2], ids=["near-zenith", "zd-40"])
def test_fast_path_is_smooth(which):
    """Velocity, acceleration and jerk of the pointing vector by finite differences: the fast
    path agrees with the same differences of atco13 (so there is no kink anywhere, node
    boundaries included), and its jerk has no steps from one sample to the next."""
    t0 = DATES_NS[0]
    target = targets_at(t0)[which]
    h = 10.0
    t = t0 - HOUR_NS + np.arange(0, 7200 + h, h).astype(np.int64) * NS
    fast = A.prepare_track(target, int(t[0]), int(t[-1]), FAST_SITE, EOP, ATMOSPHERE).direction(t)
    ref = A.direction(*atco13(target, t))
    for k, (d_fast, d_ref) in enumerate(zip(_central_derivatives(fast, h),
                                            _central_derivatives(ref, h))):
        scale = np.abs(d_ref).max()
        # The sidereal rate (7.3e-5 rad/s) to the power k + 1 sets the size; near the zenith
        # the direction swings faster.
        assert scale > 0.5 * 7.29e-5 ** (k + 1)
        assert np.abs(d_fast - d_ref).max() < 1e-4 * scale + 1e-16, (k, scale)
    # Jerk at 1 s spacing: consecutive values differ by no more than the snap allows.
    t1 = t0 + np.arange(0, 600, dtype=np.int64) * NS
    track = A.prepare_track(target, int(t1[0]), int(t1[-1]), FAST_SITE, EOP, ATMOSPHERE)
    j = _central_derivatives(track.direction(t1), 1.0)[2]
    assert np.abs(np.diff(j, axis=-1)).max() < 1e-13


@pytest.mark.parametrize("atmosphere", [ATMOSPHERE, None], ids=["refraction", "vacuum"])
def test_inverse_matches_atoc13(atmosphere):
    t0 = DATES_NS[0]
    t = t0 - HOUR_NS + np.linspace(0, 2 * HOUR_NS, 721).round().astype(np.int64)
    for target in targets_at(t0):
        az, zd = A.observed(target, t, FAST_SITE, EOP, atmosphere)
        ra, dec = A.observed_to_icrs(az, zd, t, FAST_SITE, EOP, atmosphere)
        u1, u2 = A.utc_jd(t)
        rc, dc = erfa.atoc13("A", az, zd, u1, u2, EOP.dut1_s, FAST_SITE.longitude,
                             FAST_SITE.latitude, FAST_SITE.height, EOP.xp_rad, EOP.yp_rad,
                             *erfa_args(atmosphere))
        # atoc13 removes refraction in one step, off by a few mas at zd 60 deg.
        assert radec_separation(ra, dec, rc, dc).max() < 0.01 * A.ARCSEC


@settings(max_examples=40, deadline=None, derandomize=True)
@given(ra=st.floats(0.0, 2 * math.pi), dec=st.floats(math.radians(-14.0), math.radians(65.0)),
       day=st.integers(0, 3650), hour=st.floats(0.0, 24.0))
def test_observed_to_icrs_inverts_observed(ra, dec, day, hour):
    """Closure: observed then observed_to_icrs returns the (astrometric) target place."""
    t0 = 1_500_000_000 * NS + day * DAY_NS + int(hour * 3600) * NS
    t = t0 + np.arange(0, 1800, 60, dtype=np.int64) * NS
    target = A.Target(ra, dec)
    az, zd = A.observed(target, t, FAST_SITE, EOP, ATMOSPHERE)
    ok = zd < math.radians(80.0)
    if not ok.any():
        return
    ra2, dec2 = A.observed_to_icrs(az[ok], zd[ok], t[ok], FAST_SITE, EOP, ATMOSPHERE)
    assert radec_separation(ra2, dec2, ra, dec).max() < 0.1 * MAS


@settings(max_examples=100, deadline=None, derandomize=True)
@given(az=st.floats(0.0, 2 * math.pi, exclude_max=True), zd=st.floats(1e-6, math.pi - 1e-6))
def test_direction_and_az_zd_are_inverse(az, zd):
    s = A.direction(az, zd)
    assert abs(np.linalg.norm(s) - 1.0) < 1e-15
    az2, zd2 = A.az_zd(s)
    assert abs(zd2 - zd) < 1e-12
    assert separation(az2, zd2, az, zd) < 1e-12


def test_direction_conventions():
    # North on the horizon is +y, east +x, the zenith +z.
    np.testing.assert_allclose(A.direction(0.0, math.pi / 2), [0.0, 1.0, 0.0], atol=1e-16)
    np.testing.assert_allclose(A.direction(math.pi / 2, math.pi / 2), [1.0, 0.0, 0.0],
                               atol=1e-16)
    np.testing.assert_allclose(A.direction(1.0, 0.0), [0.0, 0.0, 1.0], atol=1e-16)
    assert A.direction(np.zeros(5), np.ones(5)).shape == (3, 5)


def test_utc_jd_matches_dtf2d_including_a_leap_second_day():
    # 2016-12-31 ends in a leap second; 12:00:00 UTC is then 43200/86401 of the day.
    cases = [(2016, 12, 31, 12, 0, 0.0), (2016, 12, 31, 23, 59, 59.5), (2017, 1, 1, 0, 0, 0.25),
             (2024, 3, 9, 16, 0, 0.0)]
    import calendar
    for y, mo, d, hh, mm, ss in cases:
        t_ns = (calendar.timegm((y, mo, d, hh, mm, 0)) * NS
                + round(ss * NS))
        jd1, jd2 = A.utc_jd(np.int64(t_ns))
        ref1, ref2 = erfa.dtf2d("UTC", y, mo, d, hh, mm, ss)
        assert abs((jd1 - ref1) + (jd2 - ref2)) < 1e-14


def test_target_helpers():
    # Galactic centre.
    gc = A.Target.from_galactic(0.0, 0.0)
    assert radec_separation(gc.ra, gc.dec, math.radians(266.40499), math.radians(-28.93617)) \
        < 0.5 * A.ARCSEC
    t = A.Target.from_pm_ra_cosdec(1.0, math.radians(60.0), 2e-8, 1e-8)
    assert t.pm_ra_rad_per_yr == pytest.approx(4e-8)
    # A target given at J2016.0 is propagated back to J2000.0 for ERFA.
    t16 = A.Target(1.0, 0.5, 1e-6, -1e-6, 0.1, 0.0, epoch_jyear=2016.0)
    ra, dec, *_ = t16.at_j2000()
    assert ra == pytest.approx(1.0 - 16e-6, abs=1e-9)
    assert dec == pytest.approx(0.5 + 16e-6, abs=1e-9)
    with pytest.raises(ValueError, match="humidity"):
        A.Atmosphere(888.0, 15.0, 80.0)
    with pytest.raises(ValueError, match="radians"):
        A.EarthOrientation(0.1, 0.2, 0.3, "arcsec by mistake")
