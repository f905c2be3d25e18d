"""FAST's 19-beam receiver on the sky: where the horns sit, where each beam points, the
rotation convention, and the tracks the beams scan over a map.

Convention (docs/design.md, "Multibeam angle"):

- The layout is given on the sky at rotation 0 as each beam's offset ``(east, north)`` from the
  central beam M01 (the FAST user workshop's table, the same as FAST's own inversion tool, see
  configs/fast.yaml): a beam row (M08 M02 M01 M05 M14) runs east-west, M02 east of M01.
- ``rotation`` turns the pattern on the sky from east towards north: the receiver's +x axis
  (in the focal plane) then points along ``cos(rotation) east + sin(rotation) north`` in the
  tangent plane at the beam centre, and so does the offset of M02.
- A horn at ``d`` in the focal plane (receiver frame, metres) sits at ``p + R d`` in the site
  frame and looks through the sphere centre, ``-(p + R d) / |p + R d|``, as FAST's inversion
  tool computes it; a beam offset ``o`` (rad) on the sky therefore needs the horn at
  ``d = -r tan|o| o / |o|`` (r: the focal-surface radius).

Everything here is pure: functions over numpy arrays and a frozen dataclass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._arrays import golden_section

PATTERN_PERIOD = math.radians(60.0)   # the hexagonal pattern's symmetry


@dataclass(frozen=True)
class Receiver:
    """A multibeam receiver: beam names, their offsets on the sky at rotation 0 and the beam's
    half-power width. ``offsets`` (K, 2): (east, north) true angles from the central beam,
    rad; the first beam is the central one (offset 0)."""

    names: tuple
    offsets: np.ndarray
    spacing: float            # rad, between neighbouring beams on the sky
    half_power_width: float   # rad

    def horns(self, r: float) -> np.ndarray:
        """Horn positions (K, 3) in the receiver frame (m, z = 0) for a feed at distance ``r``
        from the sphere centre: each beam at its offset through the sphere centre."""
        o = np.asarray(self.offsets, dtype=float)
        size = np.hypot(o[:, 0], o[:, 1])
        scale = np.where(size > 0, r * np.tan(size) / np.where(size > 0, size, 1.0), 0.0)
        d = -scale[:, None] * o
        return np.concatenate([d, np.zeros((len(o), 1))], axis=1)


# --------------------------------------------------------------------------------------------
# The rotation convention


def mechanism_angle(R_feed: np.ndarray, north: np.ndarray, east: np.ndarray,
                    rotation) -> np.ndarray:
    """Multibeam angle (rad, right-handed about the feed's z axis from the feed frame
    ``R_feed`` = R_C R_AB, (N, 3, 3)) that turns the pattern to ``rotation`` (rad, from east
    towards north) on the sky, given celestial north and east (N, 3) at the beam centre."""
    rot = np.asarray(rotation, dtype=float)
    want = np.cos(rot)[..., None] * east + np.sin(rot)[..., None] * north
    return np.arctan2(np.sum(want * R_feed[:, :, 1], 1), np.sum(want * R_feed[:, :, 0], 1))


def sky_rotation(R_feed: np.ndarray, angle: np.ndarray, north: np.ndarray,
                 east: np.ndarray) -> np.ndarray:
    """Inverse of :func:`mechanism_angle`: the pattern's rotation on the sky (rad, from east
    towards north) for mechanism angles ``angle`` (N,)."""
    a = np.asarray(angle, dtype=float)
    x = np.cos(a)[:, None] * R_feed[:, :, 0] + np.sin(a)[:, None] * R_feed[:, :, 1]
    return np.arctan2(np.sum(x * north, 1), np.sum(x * east, 1))


def beam_directions(p: np.ndarray, R_feed: np.ndarray, angle: np.ndarray,
                    horns: np.ndarray) -> np.ndarray:
    """Pointing unit vectors (N, K, 3), site frame, of horns ``horns`` (K, 3; receiver frame,
    m) for feed phase centres ``p`` (N, 3), feed frames ``R_feed`` (N, 3, 3) and multibeam
    angles ``angle`` (N,): the receiver frame is ``R_feed Rz(angle)``, a horn sits at
    ``p + R_feed Rz(angle) d`` and looks through the sphere centre."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    f1, f2, f3 = R_feed[:, :, 0], R_feed[:, :, 1], R_feed[:, :, 2]
    ex, ey = c * f1 + s * f2, c * f2 - s * f1
    h = (p[:, None, :] + horns[None, :, 0, None] * ex[:, None, :]
         + horns[None, :, 1, None] * ey[:, None, :] + horns[None, :, 2, None] * f3[:, None, :])
    return -h / np.linalg.norm(h, axis=2, keepdims=True)


# --------------------------------------------------------------------------------------------
# Tracks across the scan direction


def cross_scan(offsets: np.ndarray, rotation, scan_angle: float) -> np.ndarray:
    """Cross-scan positions (..., K) of the beams for the pattern at ``rotation`` (rad, any
    shape) and a scan along ``scan_angle`` (rad from east towards north: 0 for RA rows and
    drifts, pi/2 for Dec rows): the component of each offset along ``sin(scan_angle) east +
    cos(scan_angle) north`` (north for RA rows, east for Dec rows)."""
    rot = np.asarray(rotation, dtype=float)[..., None]
    e = np.cos(rot) * offsets[:, 0] - np.sin(rot) * offsets[:, 1]
    n = np.sin(rot) * offsets[:, 0] + np.cos(rot) * offsets[:, 1]
    return math.sin(scan_angle) * e + math.cos(scan_angle) * n


def smallest_gap(positions: np.ndarray) -> np.ndarray:
    """Smallest gap between neighbouring values along the last axis."""
    return np.min(np.diff(np.sort(positions, axis=-1), axis=-1), axis=-1)


def even_rotations(offsets: np.ndarray, scan_angle: float, step_deg: float = 0.05
                   ) -> np.ndarray:
    """Rotations in [0, 2 pi) (rad, sorted) that space the pattern's own tracks most evenly for
    a scan along ``scan_angle``: the local maxima of the smallest gap between neighbouring
    tracks that reach its largest value. For FAST's hexagon, atan(sqrt(3)/4) = 23.413 deg and
    its mirror image 36.587 deg (mod 60) for RA scans and drifts, 53.413 and 6.587 deg for Dec
    scans: 19 tracks 0.19868 beam spacings apart (FAST's 23.4 and 53.4 deg)."""
    grid = np.radians(np.arange(0.0, 360.0, step_deg))
    score = smallest_gap(cross_scan(offsets, grid, scan_angle))
    top = score.max()
    left, right = np.roll(score, 1), np.roll(score, -1)
    peaks = np.nonzero((score >= left) & (score > right) & (score > top * (1 - 1e-2)))[0]
    h = math.radians(step_deg)
    best, least = golden_section(lambda r: -smallest_gap(cross_scan(offsets, r, scan_angle)),
                                 grid[peaks] - h, grid[peaks] + h, 60)
    return np.sort(best[-least >= top * (1 - 1e-9)] % (2 * math.pi))


def _wrap(x):
    return (np.asarray(x) + math.pi) % (2 * math.pi) - math.pi


def auto_rotation(offsets: np.ndarray, scan_angle: float, current: float) -> float:
    """The even rotation (:func:`even_rotations`) nearest the pattern's ``current`` rotation
    on the sky (rad), so that the mechanism turns least; of two as near (to 1e-9 rad: the
    pattern's mirror images either side of it), the smaller in [0, 2 pi)."""
    cands = even_rotations(offsets, scan_angle)
    turn = np.abs(_wrap(cands - current))
    return float(cands[int(np.argmax(turn <= turn.min() + 1e-9))])


# --------------------------------------------------------------------------------------------
# Tracks of a plan on the sky


def cross_scan_positions(ra: np.ndarray, dec: np.ndarray, ra_c: float, dec_c: float,
                         direction: str) -> np.ndarray:
    """Cross-scan position (rad) of every sample of the beams' ICRS positions ``ra``, ``dec``
    relative to the map centre (``ra_c``, ``dec_c``): for RA rows and drifts, which run along
    lines of constant Dec, ``dec - dec_c``; for Dec rows, along lines of constant RA, the true
    angle ``(ra - ra_c) cos(dec_c)`` at the map centre (how map rows are spaced)."""
    if direction == "ra":
        return np.asarray(dec, dtype=float) - dec_c
    return _wrap(np.asarray(ra, dtype=float) - ra_c) * math.cos(dec_c)


@dataclass(frozen=True)
class Coverage:
    """The tracks of a map (or a drift): each beam's mean cross-scan position on each row,
    sorted across the whole map, and the gaps between neighbouring tracks (rad)."""

    positions: np.ndarray    # (M,) sorted
    beams: np.ndarray        # (M,) beam index of each track
    rows: np.ndarray         # (M,) row index of each track
    gaps: np.ndarray         # (M - 1,)

    @property
    def gap_min(self) -> float:
        return float(self.gaps.min()) if self.gaps.size else math.nan

    @property
    def gap_max(self) -> float:
        return float(self.gaps.max()) if self.gaps.size else math.nan


def coverage(rows: list[np.ndarray]) -> Coverage:
    """The whole map's tracks from each row's cross-scan positions (a list of (N_i, K) arrays,
    one per row: samples by beams): each beam's mean over the row, all rows together, sorted."""
    pos = np.concatenate([np.mean(r, axis=0) for r in rows])
    k = rows[0].shape[1] if rows else 0
    beams = np.concatenate([np.arange(r.shape[1]) for r in rows]) if rows else np.zeros(0, int)
    row = np.repeat(np.arange(len(rows)), k) if rows else np.zeros(0, int)
    order = np.argsort(pos, kind="stable")
    p = pos[order]
    return Coverage(p, beams[order], row[order], np.diff(p))


# --------------------------------------------------------------------------------------------
# The beams' ICRS positions along a plan


@dataclass(frozen=True)
class BeamSky:
    """What it takes to put the beams on the ICRS sky: the receiver, its horns for the
    config's focal-surface radius, the site, the plan's atmosphere (None: no refraction) and
    each observation's Earth orientation (by observation name), as the planner used them."""

    receiver: Receiver
    horns: np.ndarray        # (K, 3) receiver frame, m
    site: object             # astrometry.Site
    atmosphere: object       # astrometry.Atmosphere | None
    eop: dict                # observation name -> astrometry.EarthOrientation

    def radec(self, t_ns: np.ndarray, p: np.ndarray, R_feed: np.ndarray, angle: np.ndarray,
              observation) -> tuple[np.ndarray, np.ndarray]:
        """ICRS (ra, dec), rad, (N, K), of every beam at instants ``t_ns`` (N,) for feed
        positions ``p`` (N, 3), feed frames ``R_feed`` = R_C R_AB (N, 3, 3), multibeam angles
        ``angle`` (N,) and the observation each instant belongs to (N names): each beam's
        observed direction (:func:`beam_directions`) back to ICRS with
        ``astrometry.observed_to_icrs``, as the feed's own ra/dec of a drift."""
        from . import astrometry as astro
        t = np.asarray(t_ns, dtype=np.int64)
        d = beam_directions(p, R_feed, angle, self.horns)
        az, zd = astro.az_zd(np.moveaxis(d, -1, 0))
        ra, dec = np.empty(az.shape), np.empty(az.shape)
        names = np.asarray(list(observation), dtype=object)
        for name in dict.fromkeys(names.tolist()):
            sel = np.nonzero(names == name)[0]
            r, dd = astro.observed_to_icrs(az[sel], zd[sel], t[sel, None], self.site,
                                           self.eop[name], self.atmosphere)
            ra[sel], dec[sel] = r, dd
        return ra, dec
