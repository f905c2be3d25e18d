"""Astrometry: ICRS targets to observed azimuth and zenith distance at the FAST site, fast.

Design note (frames, sign conventions, time base)
-------------------------------------------------
Time. Instants at the edges are integer nanoseconds since the Unix epoch, UTC (``t_ns``, int64).
The Unix count leaves out leap seconds, so a Unix instant is a UTC calendar date and time; it is
turned into ERFA's two-part UTC quasi-Julian date in one place, :func:`utc_jd`, which also scales
the day fraction on a day that ends in a leap second as ERFA expects. Inside the maths, time is
float seconds from an epoch held as integer ns (``SiteFrame.t_ref_ns``, the span's centre).

Frames. Azimuth is measured from north through east; ``zd`` is the observed (topocentric,
refracted when an :class:`Atmosphere` is given) zenith distance. The site frame of
:func:`direction` has x east, y north, z up. All angles are radians, heights metres.

The fast path splits ERFA's ``atco13`` (ICRS -> observed) in two:

1. Slow part, once per span: the geocentric CIRS place of the star (``apci13`` + ``atciq``:
   proper motion, parallax, light deflection, annual aberration, bias-precession-nutation) is
   computed at Chebyshev nodes and represented as a Chebyshev series in time for each component
   of its unit vector. One global polynomial over the span has no node boundaries, so the fast
   path is C-infinity in time: finite differences for velocity, acceleration and jerk see no
   kinks. The degree grows with the span (:func:`_chebyshev_degree`: 8 up to a day, 44 for
   ten days); raising it by 20 changes the place by < 1e-15 rad, i.e. rounding.
2. Fast part, per sample: the local Earth rotation angle is linear in time
   (``eral = ERA(t_ref) + along + omega * dt``, exactly what ``era00`` computes, as ERA is linear
   in UT1), then ``atioq``'s CIRS -> observed step re-implemented over numpy arrays: polar
   motion, diurnal aberration (first order, as in ``atioq``), horizon frame and the ERFA
   ``refco`` two-constant refraction with its Newton-Raphson correction. The refraction is
   written in terms of ``del / sin(zd)`` so that it stays smooth through the zenith (ERFA clamps
   ``sin(zd)`` at 1e-6 there; the values agree wherever ERFA does not clamp).

``atco13`` instead folds the observer's diurnal velocity into the relativistic aberration of
step 1 and parallax from the topocentre. For stars the differences are of second order in
v/c (about 1e-10 rad) and of the parallax times the Earth radius over 1 au (below 1e-10 rad).

The observation's Earth orientation (UT1-UTC, polar motion) is one fixed
:class:`EarthOrientation` per call; a span that crosses a leap second therefore sees UT1 jump
by 1 s unless the caller splits it there.

The inverse, :func:`observed_to_icrs`, undoes the fast part exactly (refraction by fixed-point
iteration on the forward model) and the slow part with ERFA's ``aticq``, fed with the
star-independent parameters from a Chebyshev series of ``apci13`` evaluated once per 10 s.

References: ERFA/SOFA ``atco13``, ``apci13``, ``atciq``, ``apio13``, ``atioq``, ``atoiq``,
``aticq``, ``refco``, ``era00`` and the SOFA "Astrometry Tools" cookbook.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import erfa
import numpy as np
from numpy.polynomial import chebyshev as _cheb

from .._arrays import chebyshev_nodes, golden_section, unique, unique_inverse
from ..units import DAY_NS, NS

__all__ = [
    "Site",
    "Atmosphere",
    "EarthOrientation",
    "Target",
    "SiteFrame",
    "Track",
    "utc_jd",
    "prepare_track",
    "observed",
    "observed_to_icrs",
    "direction",
    "az_zd",
    "windows_within",
    "ARCSEC",
]

ARCSEC = math.pi / (180.0 * 3600.0)
"""One arcsecond in radians."""

_UNIX_EPOCH_JD = 2440587.5

_ERA_RATE = 2.0 * math.pi * 1.00273781191135448 / 86400.0
"""Rate of the Earth rotation angle, rad per UT1 second (IAU 2000, as in ``era00``)."""

_SELMIN = 0.05
"""ERFA's minimum sine of altitude in the refraction model (about 87.1 deg zenith distance)."""

_MAX_SPAN_S = 10 * 86400.0
"""Longest span one :class:`Track` covers; plan longer stretches as several tracks."""


# ---------------------------------------------------------------------------------------------
# Inputs


@dataclass(frozen=True)
class Site:
    """Observatory position on the WGS84 ellipsoid.

    ``longitude`` east-positive and geodetic ``latitude`` in rad, ``height`` above the
    ellipsoid in m.
    """

    longitude: float
    latitude: float
    height: float

    def __post_init__(self):
        if not (math.isfinite(self.longitude) and math.isfinite(self.latitude)
                and math.isfinite(self.height)):
            raise ValueError(f"Site: non-finite coordinates {self!r}")
        if abs(self.latitude) > math.pi / 2:
            raise ValueError(f"Site: latitude {self.latitude} rad is outside [-pi/2, pi/2]")


@dataclass(frozen=True)
class Atmosphere:
    """Ambient conditions at the site for ERFA's ``refco`` refraction model.

    ``pressure_hpa`` in hPa, ``temperature_c`` in deg C, ``humidity`` relative, 0-1, and the
    observing ``wavelength_m`` in m (default 0.21 m, the 21 cm line; ``refco`` uses its radio
    formula for any wavelength above 100 micrometres). Pass ``None`` instead of an
    :class:`Atmosphere` for no refraction.
    """

    pressure_hpa: float
    temperature_c: float
    humidity: float
    wavelength_m: float = 0.21

    def __post_init__(self):
        if not 0.0 <= self.humidity <= 1.0:
            raise ValueError(f"Atmosphere: humidity {self.humidity} is outside 0-1 "
                             "(write relative humidity as a fraction, e.g. 0.8)")
        if not 0.0 < self.pressure_hpa < 2000.0:
            raise ValueError(f"Atmosphere: pressure {self.pressure_hpa} hPa is not plausible; "
                             "use None for no refraction")
        if not -150.0 < self.temperature_c < 200.0:
            raise ValueError(f"Atmosphere: temperature {self.temperature_c} degC "
                             "is outside ERFA's range")
        if not self.wavelength_m > 0.0:
            raise ValueError(f"Atmosphere: wavelength {self.wavelength_m} m must be positive")

    @property
    def wavelength_um(self) -> float:
        """Wavelength in micrometres, the unit ERFA's ``wl`` argument takes."""
        return self.wavelength_m * 1e6


@dataclass(frozen=True)
class EarthOrientation:
    """Earth orientation for one observation.

    ``dut1_s`` = UT1-UTC in s, ``xp_rad``, ``yp_rad`` the polar motion in rad, and ``source`` a
    human-readable note of where the values came from (shown in plan reports).
    """

    dut1_s: float
    xp_rad: float
    yp_rad: float
    source: str

    def __post_init__(self):
        if not abs(self.dut1_s) < 1.0:
            raise ValueError(f"EarthOrientation: UT1-UTC {self.dut1_s} s is outside (-1, 1) s")
        if not (abs(self.xp_rad) < 10 * ARCSEC and abs(self.yp_rad) < 10 * ARCSEC):
            raise ValueError(f"EarthOrientation: polar motion ({self.xp_rad}, {self.yp_rad}) rad "
                             "is implausibly large; it is in radians, not arcsec")

    @classmethod
    def zero(cls, source: str = "none: UT1-UTC and polar motion taken as 0") -> EarthOrientation:
        """UT1-UTC = 0 and no polar motion (errors up to 0.9 s of time, 0.5 arcsec of pole)."""
        return cls(0.0, 0.0, 0.0, source)


@dataclass(frozen=True)
class Target:
    """A sidereal target: ICRS catalogue place with optional space motion.

    ``ra``, ``dec`` in rad at ``epoch_jyear`` (Julian epoch, TDB; 2000.0 = J2000.0).
    ``pm_ra_rad_per_yr`` is dRA/dt (not multiplied by cos dec), the convention ERFA uses; build
    from catalogue mu_alpha* with :meth:`from_pm_ra_cosdec`. ``pm_dec_rad_per_yr`` is dDec/dt,
    ``parallax_arcsec`` in arcsec and ``rv_km_per_s`` in km/s, positive receding.
    """

    ra: float
    dec: float
    pm_ra_rad_per_yr: float = 0.0
    pm_dec_rad_per_yr: float = 0.0
    parallax_arcsec: float = 0.0
    rv_km_per_s: float = 0.0
    epoch_jyear: float = 2000.0

    def __post_init__(self):
        if not (math.isfinite(self.ra) and math.isfinite(self.dec)):
            raise ValueError(f"Target: non-finite position {self!r}")
        if abs(self.dec) > math.pi / 2:
            raise ValueError(f"Target: dec {self.dec} rad is outside [-pi/2, pi/2]")
        if self.parallax_arcsec < 0.0:
            raise ValueError(f"Target: parallax {self.parallax_arcsec} arcsec is negative")

    @classmethod
    def from_pm_ra_cosdec(cls, ra: float, dec: float, pm_ra_cosdec_rad_per_yr: float,
                          pm_dec_rad_per_yr: float = 0.0, parallax_arcsec: float = 0.0,
                          rv_km_per_s: float = 0.0, epoch_jyear: float = 2000.0) -> Target:
        """Build from mu_alpha* = dRA/dt cos(dec) (rad/yr), as catalogues such as Gaia list it."""
        cosdec = math.cos(dec)
        if cosdec < 1e-12:
            raise ValueError("Target.from_pm_ra_cosdec: dRA/dt is undefined at a pole")
        return cls(ra, dec, pm_ra_cosdec_rad_per_yr / cosdec, pm_dec_rad_per_yr,
                   parallax_arcsec, rv_km_per_s, epoch_jyear)

    @classmethod
    def from_galactic(cls, l: float, b: float) -> Target:  # noqa: E741 (the usual symbol)
        """Galactic longitude ``l`` and latitude ``b`` (rad) to an ICRS target (``erfa.g2icrs``)."""
        ra, dec = erfa.g2icrs(l, b)
        return cls(float(ra), float(dec))

    def place_at(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        """ICRS (ra, dec) in rad at the instants ``t_ns`` (UTC ns): the catalogue place moved
        by the space motion from ``epoch_jyear`` (``erfa.pmsafe``, TT for TDB: 2 ms apart),
        with no parallax, aberration or light deflection applied. A target without proper
        motion stays where it is."""
        t = np.asarray(t_ns, dtype=np.int64)
        if self.pm_ra_rad_per_yr == 0.0 and self.pm_dec_rad_per_yr == 0.0:
            return np.full(t.shape, self.ra), np.full(t.shape, self.dec)
        e1, e2 = erfa.epj2jd(self.epoch_jyear)
        tt1, tt2 = _tt_jd(t)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", erfa.ErfaWarning)
            ra, dec, *_ = erfa.pmsafe(self.ra, self.dec, self.pm_ra_rad_per_yr,
                                      self.pm_dec_rad_per_yr, self.parallax_arcsec,
                                      self.rv_km_per_s, e1, e2, tt1, tt2)
        return np.mod(ra, 2 * math.pi), dec

    def at_j2000(self) -> tuple[float, float, float, float, float, float]:
        """(ra, dec, pm_ra, pm_dec, parallax_arcsec, rv_km_per_s) at J2000.0, ERFA's epoch.

        A target given at another epoch is propagated with ``erfa.pmsafe``.
        """
        args = (self.ra, self.dec, self.pm_ra_rad_per_yr, self.pm_dec_rad_per_yr,
                self.parallax_arcsec, self.rv_km_per_s)
        if self.epoch_jyear == 2000.0:
            return args
        e1, e2 = erfa.epj2jd(self.epoch_jyear)
        with warnings.catch_warnings():
            # pmsafe warns when it has to assume a minimum parallax; that is what we want.
            warnings.simplefilter("ignore", erfa.ErfaWarning)
            out = erfa.pmsafe(*args, e1, e2, erfa.DJ00, 0.0)
        return tuple(float(x) for x in out)


# ---------------------------------------------------------------------------------------------
# Time


def utc_jd(t_ns) -> tuple[np.ndarray, np.ndarray]:
    """Unix-epoch UTC nanoseconds to ERFA's two-part UTC quasi-Julian date (days).

    The first part is the Julian date of the UTC midnight that starts the day, the second the
    fraction of that day. On a day that ends in a leap second ERFA counts the fraction over
    86401 s, and so does this (the leap second itself has no Unix representation).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    days, rem = np.divmod(t, DAY_NS)
    jd1 = _UNIX_EPOCH_JD + days.astype(np.float64)
    day_s = np.full(days.shape, 86400.0)
    for d in unique(days):
        # A leap day is one whose TAI-UTC at the next midnight differs from that at this one.
        step = _tai_utc_s(_UNIX_EPOCH_JD + d + 1.0) - _tai_utc_s(_UNIX_EPOCH_JD + d)
        if step != 0.0:
            day_s[days == d] = 86400.0 + step
    jd2 = rem.astype(np.float64) / NS / day_s
    return jd1, jd2


def _tai_utc_s(jd_midnight: float) -> float:
    y, m, d, _ = erfa.jd2cal(jd_midnight, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)  # "dubious year" past ERFA's table
        return float(erfa.dat(y, m, d, 0.0))


def _tt_jd(t_ns) -> tuple[np.ndarray, np.ndarray]:
    """Two-part TT Julian date (used for TDB, as ERFA's ``*13`` functions do)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        tai1, tai2 = erfa.utctai(*utc_jd(t_ns))
    return erfa.taitt(tai1, tai2)


# ---------------------------------------------------------------------------------------------
# Chebyshev series in time


@dataclass(frozen=True, eq=False)
class _Series:
    """Chebyshev series on [mid_s - half_s, mid_s + half_s] (s from ``Track.t_ref_ns``).

    ``coef`` has shape (degree + 1, k) for k functions.
    """

    mid_s: float
    half_s: float
    coef: np.ndarray

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        """Values, shape (k,) + t_s.shape."""
        return _cheb.chebval((t_s - self.mid_s) / self.half_s, self.coef)


def _chebyshev_fit(mid_s: float, half_s: float, values: np.ndarray) -> _Series:
    """Interpolating series through values (n, k) at the n first-kind Chebyshev nodes."""
    n = values.shape[0]
    k = np.arange(n)
    basis = np.cos(np.pi * np.outer(np.arange(n), k + 0.5) / n)  # basis[j, node]
    coef = (2.0 / n) * basis @ values
    coef[0] *= 0.5
    return _Series(mid_s, half_s, coef)


def _chebyshev_degree(span_s: float) -> int:
    """Degree for a span: 8 holds 1 day to below 1e-12 rad; the 13.7 d nutation term and the
    annual aberration need about 4 more per extra day."""
    return 8 + 4 * max(0, math.ceil(span_s / 86400.0) - 1)


# ---------------------------------------------------------------------------------------------
# The fast path


@dataclass(frozen=True)
class SiteFrame:
    """The per-sample CIRS <-> observed step for one site, Earth orientation and atmosphere.

    ``t_ref_ns`` is the time origin (UTC ns); ``eral_ref`` the local Earth rotation angle there
    (rad, ERA + longitude + s', adjusted for polar motion as in ERFA ``apio13``); ``xpl``,
    ``ypl`` polar motion with respect to the local meridian (rad); ``sphi``, ``cphi`` sine and
    cosine of the geodetic latitude; ``diurab`` the diurnal aberration (rad); ``refa``, ``refb``
    ERFA's refraction constants (rad; zero without an atmosphere).
    """

    t_ref_ns: int
    eral_ref: float
    xpl: float
    ypl: float
    sphi: float
    cphi: float
    diurab: float
    refa: float
    refb: float

    @classmethod
    def build(cls, t_ref_ns: int, site: Site, eop: EarthOrientation,
              atmosphere: Atmosphere | None) -> SiteFrame:
        """ERFA ``apio13`` at ``t_ref_ns``: one call, about 10 us."""
        u1, u2 = utc_jd(np.int64(t_ref_ns))
        if atmosphere is None:
            phpa = tc = rh = 0.0
            wl_um = 210000.0
        else:
            phpa, tc, rh = atmosphere.pressure_hpa, atmosphere.temperature_c, atmosphere.humidity
            wl_um = atmosphere.wavelength_um
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", erfa.ErfaWarning)  # "dubious year"
            a = erfa.apio13(u1, u2, eop.dut1_s, site.longitude, site.latitude, site.height,
                            eop.xp_rad, eop.yp_rad, phpa, tc, rh, wl_um)
        return cls(int(t_ref_ns), *(float(a[k]) for k in (
            "eral", "xpl", "ypl", "sphi", "cphi", "diurab", "refa", "refb")))

    def local_era(self, t_s: np.ndarray) -> np.ndarray:
        """Local Earth rotation angle (rad, not wrapped) at ``t_s`` s from ``t_ref_ns``.

        ERA is linear in UT1 (``era00``) and UT1 - UTC is fixed for the observation.
        """
        return self.eral_ref + _ERA_RATE * t_s


@dataclass(frozen=True, eq=False)
class Track:
    """Everything the per-sample observed place needs, for one target over one span.

    Built by :func:`prepare_track`; evaluate with :meth:`observed` or :meth:`direction`.
    ``t_start_ns``/``t_end_ns`` bound the span covered (UTC ns), ``cirs`` is the Chebyshev
    series of the geocentric CIRS unit vector in s from ``frame.t_ref_ns``.
    """

    t_start_ns: int
    t_end_ns: int
    cirs: _Series
    frame: SiteFrame

    def seconds(self, t_ns) -> np.ndarray:
        """Float seconds from ``frame.t_ref_ns``; raises ValueError outside the span."""
        t = np.asarray(t_ns, dtype=np.int64)
        if t.size and (t.min() < self.t_start_ns or t.max() > self.t_end_ns):
            raise ValueError(f"Track: instants {int(t.min())}..{int(t.max())} ns lie outside "
                             f"the prepared span {self.t_start_ns}..{self.t_end_ns} ns; "
                             "prepare the track over the whole span")
        return (t - self.frame.t_ref_ns).astype(np.float64) / NS

    def horizon_true(self, t_ns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unrefracted topocentric unit vector in ERFA's horizon frame (x south, y east, z up)."""
        t_s = self.seconds(t_ns)
        c = self.cirs(t_s)
        c = c / np.sqrt(np.sum(c * c, axis=0))
        theta = self.frame.local_era(t_s)
        ct, st = np.cos(theta), np.sin(theta)
        # CIRS -> Cartesian -HA, Dec (atioq: S2c(ri - eral, di)).
        x = c[0] * ct + c[1] * st
        y = c[1] * ct - c[0] * st
        return _hadec_to_horizon(self.frame, x, y, c[2])

    def horizon_observed(self, t_ns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Observed (refracted) horizon-frame vector (x south, y east, z up), not normalised."""
        return _refract(self.frame, *self.horizon_true(t_ns))

    def observed(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        """Observed azimuth (rad, 0..2pi, N through E) and zenith distance (rad) per sample."""
        xo, yo, zo = self.horizon_observed(t_ns)
        az = np.mod(np.arctan2(yo, -xo), 2.0 * np.pi)
        zd = np.arctan2(np.hypot(xo, yo), zo)
        return az, zd

    def direction(self, t_ns) -> np.ndarray:
        """Observed pointing unit vector, shape (3,) + t_ns.shape, site frame x east, y north,
        z up. Smooth through the zenith, where azimuth is not.
        """
        xo, yo, zo = self.horizon_observed(t_ns)
        s = np.stack([yo, -xo, zo])
        return s / np.sqrt(np.sum(s * s, axis=0))


def _hadec_to_horizon(tr: SiteFrame, x, y, z):
    """atioq's polar motion, diurnal aberration and -HA,Dec -> Az,El (S=0, E=90) steps."""
    sx, cx = math.sin(tr.xpl), math.cos(tr.xpl)
    sy, cy = math.sin(tr.ypl), math.cos(tr.ypl)
    xhd = cx * x + sx * z
    yhd = sx * sy * x + cy * y - cx * sy * z
    zhd = -sx * cy * x + sy * y + cx * cy * z
    f = 1.0 - tr.diurab * yhd
    xhdt = f * xhd
    yhdt = f * (yhd + tr.diurab)
    zhdt = f * zhd
    return (tr.sphi * xhdt - tr.cphi * zhdt, yhdt, tr.cphi * xhdt + tr.sphi * zhdt)


def _refract(tr: SiteFrame, xt, yt, zt):
    """ERFA atioq's refraction (A tan z + B tan^3 z with one Newton-Raphson step).

    Written with g = del / sin(z) so that it is smooth at the zenith: ERFA's del * z / r and
    del * r become g * cos(z) and g * r^2.
    """
    if tr.refa == 0.0 and tr.refb == 0.0:
        return xt, yt, zt
    r2 = xt * xt + yt * yt
    z = np.maximum(zt, _SELMIN)
    z2 = z * z
    w = tr.refb * r2 / z2
    g = (tr.refa + w) / z / (1.0 + (tr.refa + 3.0 * w) / z2)
    cosdel = 1.0 - 0.5 * g * g * r2
    f = cosdel - g * z
    return xt * f, yt * f, cosdel * zt + g * r2


def _unrefract(tr: SiteFrame, az, zd_obs):
    """Inverse of :func:`_refract` for given observed az, zd: true horizon vector.

    Fixed-point iteration on the forward model from ERFA atoiq's one-step inverse; each step
    shrinks the error by about refa / cos^2(zd) (5e-4 at 40 deg, 0.04 at 85 deg).
    """
    ca, sa = np.cos(az), np.sin(az)
    zd = np.asarray(zd_obs, dtype=np.float64)
    if tr.refa == 0.0 and tr.refb == 0.0:
        sz = np.sin(zd)
        return -ca * sz, sa * sz, np.cos(zd)
    tz = np.tan(np.minimum(zd, math.acos(_SELMIN)))
    zt = zd + (tr.refa + tr.refb * tz * tz) * tz
    for _ in range(4):
        sz = np.sin(zt)
        xo, yo, zo = _refract(tr, -ca * sz, sa * sz, np.cos(zt))
        zt = zt + (zd - np.arctan2(np.hypot(xo, yo), zo))
    sz = np.sin(zt)
    return -ca * sz, sa * sz, np.cos(zt)


def _span(t_start_ns: int, t_end_ns: int) -> tuple[int, float]:
    """Reference instant (span centre, ns) and half-span (s, at least 1 s)."""
    if t_end_ns < t_start_ns:
        raise ValueError(f"span end {t_end_ns} ns is before its start {t_start_ns} ns")
    span_s = (t_end_ns - t_start_ns) / NS
    if span_s > _MAX_SPAN_S:
        raise ValueError(f"span of {span_s / 86400:.1f} d is longer than the "
                         f"{_MAX_SPAN_S / 86400:.0f} d one track covers; split it")
    t_ref = t_start_ns + (t_end_ns - t_start_ns) // 2
    return t_ref, max(0.5 * span_s, 1.0)


def _node_astrom(t_ref_ns: int, half_s: float, n: int):
    """apci13 (geocentric ICRS <-> CIRS) parameters at the n Chebyshev nodes of the span."""
    nodes_s = half_s * chebyshev_nodes(n)
    nodes_ns = t_ref_ns + np.round(nodes_s * NS).astype(np.int64)
    tt1, tt2 = _tt_jd(nodes_ns)
    astrom, _eo = erfa.apci13(tt1, tt2)
    # Nodes are rounded to whole ns and the series is fitted as if at the exact abscissae:
    # a shift below 0.5 ns, which moves the place by < 1e-19 rad.
    return (nodes_ns - t_ref_ns).astype(np.float64) / NS, astrom


def prepare_track(target: Target, t_start_ns: int, t_end_ns: int, site: Site,
                  eop: EarthOrientation, atmosphere: Atmosphere | None) -> Track:
    """Compute the slowly varying part of the observed place of ``target`` for a span.

    ``t_start_ns``..``t_end_ns`` (UTC ns, inclusive) is the span the returned :class:`Track`
    may be evaluated on, at most 10 days. Costs a few ERFA ``apci13`` calls (about 70 us each).
    """
    t_start_ns, t_end_ns = int(t_start_ns), int(t_end_ns)
    t_ref, half_s = _span(t_start_ns, t_end_ns)
    n = _chebyshev_degree(2.0 * half_s) + 1
    _nodes_s, astrom = _node_astrom(t_ref, half_s, n)
    ri, di = erfa.atciq(*target.at_j2000(), astrom)
    series = _chebyshev_fit(0.0, half_s, erfa.s2c(ri, di))
    return Track(t_start_ns, t_end_ns, series, SiteFrame.build(t_ref, site, eop, atmosphere))


def observed(target: Target, t_ns, site: Site, eop: EarthOrientation,
             atmosphere: Atmosphere | None) -> tuple[np.ndarray, np.ndarray]:
    """Observed azimuth and zenith distance of ``target`` at instants ``t_ns`` (UTC ns).

    Returns ``(az, zd)`` in rad, arrays shaped like ``t_ns``: azimuth 0..2pi from north through
    east, topocentric zenith distance, refracted when ``atmosphere`` is given. Agrees with
    ``erfa.atco13`` per sample to about 1 mas; smooth (C-infinity) in time over the span.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size == 0:
        return np.zeros(t.shape), np.zeros(t.shape)
    track = prepare_track(target, int(t.min()), int(t.max()), site, eop, atmosphere)
    return track.observed(t)


def observed_to_icrs(az, zd, t_ns, site: Site, eop: EarthOrientation,
                     atmosphere: Atmosphere | None) -> tuple[np.ndarray, np.ndarray]:
    """Observed (az, zd) in rad at instants ``t_ns`` (UTC ns) to ICRS astrometric (ra, dec).

    The inverse of :func:`observed` for a target without space motion (what ``erfa.atoc13``
    returns): ``ra`` 0..2pi, ``dec`` in rad, arrays of the broadcast shape. Refraction is
    removed by iterating the forward model; the star-independent parameters are held per 10 s
    bin of the span. ``observed`` then ``observed_to_icrs`` closes to about 0.02 mas;
    ``atoc13``, whose refraction inverse is one step, differs by 0.1 mas at zd 50 deg and a
    few mas at 60 deg.
    """
    az, zd, t = np.broadcast_arrays(np.asarray(az, np.float64), np.asarray(zd, np.float64),
                                    np.asarray(t_ns, dtype=np.int64))
    shape = t.shape
    az, zd, t = az.ravel(), zd.ravel(), t.ravel()
    if t.size == 0:
        return np.zeros(shape), np.zeros(shape)
    t_start, t_end = int(t.min()), int(t.max())
    t_ref, half_s = _span(t_start, t_end)
    frame = SiteFrame.build(t_ref, site, eop, atmosphere)
    t_s = (t - t_ref).astype(np.float64) / NS
    xa, ya, za = _unrefract(frame, az, zd)
    # Az,El (S=0,E=90) -> -HA,Dec, then undo diurnal aberration and polar motion (atoiq).
    xm = frame.sphi * xa + frame.cphi * za
    ym = ya
    zm = -frame.cphi * xa + frame.sphi * za
    f = 1.0 + frame.diurab * ym
    xhd, yhd, zhd = f * xm, f * (ym - frame.diurab), f * zm
    sx, cx = math.sin(frame.xpl), math.cos(frame.xpl)
    sy, cy = math.sin(frame.ypl), math.cos(frame.ypl)
    x = cx * xhd + sx * sy * yhd - sx * cy * zhd
    y = cy * yhd + sy * zhd
    z = sx * xhd - cx * sy * yhd + cx * cy * zhd
    theta = frame.local_era(t_s)
    ct, st = np.cos(theta), np.sin(theta)
    ri = np.arctan2(x * st + y * ct, x * ct - y * st)
    di = np.arctan2(z, np.hypot(x, y))
    astrom = _astrom_per_sample(t_ref, half_s, t_s)
    rc, dc = erfa.aticq(ri, di, astrom)
    return np.mod(rc, 2.0 * np.pi).reshape(shape), np.asarray(dc).reshape(shape)


_ASTROM_FIELDS = ("pmt", "eb", "eh", "em", "v", "bm1", "bpn")


_ASTROM_STEP_S = 10.0
"""Samples of :func:`observed_to_icrs` share the star-independent parameters of their 10 s
bin: annual aberration moves a place by up to 2e-10 rad (0.04 mas) in 5 s."""


def _astrom_per_sample(t_ref_ns: int, half_s: float, t_s: np.ndarray) -> np.ndarray:
    """apci13 parameters for each sample, from a Chebyshev series through the node values,
    evaluated once per 10 s bin."""
    n = _chebyshev_degree(2.0 * half_s) + 1
    _nodes, node_astrom = _node_astrom(t_ref_ns, half_s, n)
    columns = [node_astrom[name].reshape(n, -1) for name in _ASTROM_FIELDS]
    series = _chebyshev_fit(0.0, half_s, np.concatenate(columns, axis=1))
    t_min = float(t_s.min())
    bins = np.floor((t_s - t_min) / _ASTROM_STEP_S).astype(np.int64)
    used, index = unique_inverse(bins)
    values = series(t_min + (used + 0.5) * _ASTROM_STEP_S)  # (k, bins)
    per_bin = np.zeros(used.shape, dtype=node_astrom.dtype)
    start = 0
    for name, column in zip(_ASTROM_FIELDS, columns):
        width = column.shape[1]
        per_bin[name] = values[start:start + width].T.reshape(per_bin[name].shape)
        start += width
    return per_bin[index.ravel()]


# ---------------------------------------------------------------------------------------------
# Pointing vectors


def direction(az, zd) -> np.ndarray:
    """Unit pointing vector(s) (sin zd sin az, sin zd cos az, cos zd), shape (3,) + shape.

    Site frame: x east, y north, z up; ``az`` from north through east, ``zd`` from the zenith,
    both rad.
    """
    az = np.asarray(az, dtype=np.float64)
    zd = np.asarray(zd, dtype=np.float64)
    sz = np.sin(zd)
    return np.stack(np.broadcast_arrays(sz * np.sin(az), sz * np.cos(az), np.cos(zd)))


def az_zd(s) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`direction`: ``s`` shape (3, ...) (need not be unit) to (az, zd) in rad.

    ``az`` is 0..2pi (0 at the zenith itself), ``zd`` 0..pi.
    """
    s = np.asarray(s, dtype=np.float64)
    horizontal = np.hypot(s[0], s[1])
    return np.mod(np.arctan2(s[0], s[1]), 2.0 * np.pi), np.arctan2(horizontal, s[2])


# ---------------------------------------------------------------------------------------------
# Visibility


def windows_within(target: Target, day_start_ns: int, day_end_ns: int, site: Site,
                   eop: EarthOrientation, atmosphere: Atmosphere | None,
                   max_zd: float, *, step_s: float = 300.0,
                   tol_ns: int = 10_000_000) -> list[tuple[int, int]]:
    """Intervals within [day_start_ns, day_end_ns] (UTC ns) where the observed zd <= max_zd.

    Returns a sorted list of ``(start_ns, end_ns)``; a window open at either end of the span
    starts or ends there. Sampling every ``step_s`` s finds the crossings and the extrema of zd
    (refined by golden-section search, so a window shorter than the step is not lost), then
    bisection places each crossing to ``tol_ns`` (default 10 ms). ``max_zd`` in rad.
    """
    day_start_ns, day_end_ns = int(day_start_ns), int(day_end_ns)
    track = prepare_track(target, day_start_ns, day_end_ns, site, eop, atmosphere)

    def excess(t):
        return track.observed(np.asarray(t, dtype=np.int64))[1] - max_zd

    n = max(2, int(math.ceil((day_end_ns - day_start_ns) / (step_s * NS))) + 1)
    grid = unique(np.linspace(day_start_ns, day_end_ns, n).round().astype(np.int64))
    grid = np.concatenate([grid, _extrema(excess, grid)])
    grid = unique(grid)
    e = excess(grid)
    inside = e <= 0.0
    # Bisect every sign change at once.
    change = np.nonzero(inside[1:] != inside[:-1])[0]
    lo, hi = grid[change].copy(), grid[change + 1].copy()
    lo_inside = inside[change]
    while lo.size and np.any(hi - lo > tol_ns):
        mid = lo + (hi - lo) // 2
        mid_inside = excess(mid) <= 0.0
        same = mid_inside == lo_inside
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    # The crossing instant: the last inside sample of a setting, the first of a rising.
    crossing = np.where(lo_inside, lo, hi)
    windows = []
    start = day_start_ns if inside[0] else None
    for c, was_inside in zip(crossing, lo_inside):
        if was_inside:
            windows.append((start, int(c)))
            start = None
        else:
            start = int(c)
    if start is not None:
        windows.append((start, day_end_ns))
    return windows


def _extrema(f, grid: np.ndarray) -> np.ndarray:
    """Refined instants of interior local extrema of f sampled on grid (golden section)."""
    if grid.size < 3:
        return np.zeros(0, dtype=np.int64)
    v = f(grid)
    d = np.diff(v)
    idx = np.nonzero(np.sign(d[1:]) * np.sign(d[:-1]) <= 0)[0] + 1
    if idx.size == 0:
        return np.zeros(0, dtype=np.int64)
    sign = np.where(d[idx - 1] < 0, 1.0, -1.0)  # +1: a minimum, search for the least value
    t, _ = golden_section(lambda c: sign * f(c.round().astype(np.int64)), grid[idx - 1],
                          grid[idx + 1], 60, tol=1e6)
    return t.round().astype(np.int64)
