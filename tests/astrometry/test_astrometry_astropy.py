"""The fast path against astropy's ICRS -> AltAz, an independent implementation over ERFA.

How both get the same Earth orientation, with no network: astropy reads the finals2000A.all
shipped by astropy-iers-data (``IERS_A.open(IERS_A_FILE)``), set as its Earth orientation table
for the test; fastplan parses the same file with ``iers.bundled_astropy_table()``. The test
checks that the two readers give the same UT1-UTC and polar motion at the observation's centre,
then pins astropy's UT1-UTC to that one value (``Time.delta_ut1_utc``), as fastplan holds it
fixed for an observation. Astropy interpolates the polar motion per sample (it changes by
about 1 mas a day, well inside the tolerance).
"""

from __future__ import annotations

import math

import erfa
import numpy as np
import pytest

from astro_reference import ATMOSPHERE, FAST_SITE, separation
from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import NS
from fastplan_cli.input import iers

astropy = pytest.importorskip("astropy")
import astropy.units as u  # noqa: E402
from astropy.coordinates import AltAz, EarthLocation, SkyCoord  # noqa: E402
from astropy.time import Time  # noqa: E402
from astropy.utils import iers as aiers  # noqa: E402

T0_NS = 1_710_000_000 * NS  # 2024-03-09 16:00 UTC, measured IERS values


@pytest.fixture(scope="module")
def tables():
    ours = iers.bundled_astropy_table()
    if ours is None:
        pytest.skip("astropy-iers-data is not installed")
    theirs = aiers.IERS_A.open(aiers.IERS_A_FILE)
    with aiers.earth_orientation_table.set(theirs):
        yield ours, theirs


def _astropy_altaz(target, t_ns, dut1_s, atmosphere):
    t = Time(t_ns // NS, (t_ns % NS) / NS, format="unix", scale="utc")
    t.delta_ut1_utc = dut1_s
    loc = EarthLocation.from_geodetic(math.degrees(FAST_SITE.longitude) * u.deg,
                                      math.degrees(FAST_SITE.latitude) * u.deg,
                                      FAST_SITE.height * u.m, ellipsoid="WGS84")
    if atmosphere is None:
        frame = AltAz(obstime=t, location=loc)  # pressure 0: no refraction
    else:
        frame = AltAz(obstime=t, location=loc, pressure=atmosphere.pressure_hpa * u.hPa,
                      temperature=atmosphere.temperature_c * u.deg_C,
                      relative_humidity=atmosphere.humidity,
                      obswl=atmosphere.wavelength_m * u.m)
    c = SkyCoord(target.ra * u.rad, target.dec * u.rad, frame="icrs").transform_to(frame)
    return c.az.to_value(u.rad), math.pi / 2 - c.alt.to_value(u.rad)


def test_same_earth_orientation_from_both_readers(tables):
    ours, theirs = tables
    mjd = iers.unix_ns_to_mjd(T0_NS)
    eo = ours.orientation_at(T0_NS)
    t = Time(mjd, format="mjd", scale="utc")
    assert float(theirs.ut1_utc(t).to_value(u.s)) == pytest.approx(eo.dut1_s, abs=1e-7)
    xp, yp = theirs.pm_xy(t)
    assert xp.to_value(u.rad) == pytest.approx(eo.xp_rad, abs=1e-13)
    assert yp.to_value(u.rad) == pytest.approx(eo.yp_rad, abs=1e-13)
    # Across the 2016 leap second too.
    t = Time(57753.5, format="mjd", scale="utc")
    assert float(theirs.ut1_utc(t).to_value(u.s)) == pytest.approx(ours.at(57753.5)[0],
                                                                    abs=1e-7)


@pytest.mark.parametrize("atmosphere", [ATMOSPHERE, None], ids=["refraction", "vacuum"])
def test_fast_path_matches_astropy_altaz(tables, atmosphere):
    ours, _ = tables
    eo = ours.orientation_at(T0_NS)
    t = T0_NS + np.linspace(-3 * 3600, 3 * 3600, 241).round().astype(np.int64) * NS
    lat = math.degrees(FAST_SITE.latitude)
    # On the meridian at T0 (ERA + longitude, to a degree): near the zenith, near the 40 deg
    # limit south and north, and a lower target.
    meridian_deg = math.degrees(float(erfa.era00(*A.utc_jd(np.int64(T0_NS))))
                                + FAST_SITE.longitude)
    for ra_deg, dec_deg in [(meridian_deg, lat + 0.001), (meridian_deg + 5, lat - 39.0),
                            (meridian_deg - 5, lat + 39.0), (meridian_deg + 40, 0.0)]:
        target = A.Target(math.radians(ra_deg % 360), math.radians(dec_deg))
        az, zd = A.observed(target, t, FAST_SITE, eo, atmosphere)
        az_ref, zd_ref = _astropy_altaz(target, t, eo.dut1_s, atmosphere)
        above = zd_ref < math.radians(80.0)
        assert above.sum() > 20
        sep = separation(az, zd, az_ref, zd_ref)[above]
        # Requirement 0.5 arcsec; measured about 0.3 mas, so hold it to 0.01 arcsec.
        assert sep.max() < 0.01 * A.ARCSEC, (ra_deg, dec_deg, sep.max() / A.ARCSEC)
