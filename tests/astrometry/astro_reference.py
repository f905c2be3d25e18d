"""Shared test inputs for tests/astrometry: the FAST site, Earth orientation, atmosphere and
ERFA reference transforms (imported by the test modules; the name is unique on purpose)."""

from __future__ import annotations

import math

import erfa
import numpy as np

from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import NS

FAST_SITE = A.Site(math.radians(106.856594), math.radians(25.652939), 1110.0)
# Non-zero UT1-UTC and polar motion, of the size the IERS publishes.
EOP = A.EarthOrientation(-0.3217, 0.231 * A.ARCSEC, 0.367 * A.ARCSEC, "test values")
ATMOSPHERE = A.Atmosphere(888.0, 15.0, 0.8)  # fast-facts.md defaults, 21 cm

# 2024-03-09 16:00 UTC, 2019-06-21 00:00 UTC, 2026-11-29 08:30 UTC
DATES_NS = [1_710_000_000 * NS, 1_561_075_200 * NS,
            1_795_941_000 * NS]


def erfa_args(atmosphere):
    if atmosphere is None:
        return 0.0, 0.0, 0.0, 210000.0
    return (atmosphere.pressure_hpa, atmosphere.temperature_c, atmosphere.humidity,
            atmosphere.wavelength_um)


def atco13(target, t_ns, site=FAST_SITE, eop=EOP, atmosphere=ATMOSPHERE):
    """ERFA's full per-sample ICRS -> observed transform: (az, zd) in rad."""
    u1, u2 = A.utc_jd(t_ns)
    out = erfa.atco13(*target.at_j2000(), u1, u2, eop.dut1_s, site.longitude, site.latitude,
                      site.height, eop.xp_rad, eop.yp_rad, *erfa_args(atmosphere))
    return out[0], out[1]


def separation(az1, zd1, az2, zd2):
    """Great-circle separation (rad) between two (az, zd) directions, elementwise."""
    s1, s2 = A.direction(az1, zd1), A.direction(az2, zd2)
    return np.arctan2(np.linalg.norm(np.cross(s1, s2, axis=0), axis=0), np.sum(s1 * s2, axis=0))


def radec_separation(ra1, dec1, ra2, dec2):
    v1, v2 = erfa.s2c(ra1, dec1), erfa.s2c(ra2, dec2)
    return np.arctan2(np.linalg.norm(np.cross(v1, v2), axis=-1), np.sum(v1 * v2, axis=-1))
