"""Visibility windows against brute-force sampling at 1 s."""

from __future__ import annotations

import math

import erfa
import numpy as np
import pytest

from astro_reference import ATMOSPHERE, EOP, FAST_SITE, atco13
from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import DAY_NS, NS

DAY0_NS = 1_709_942_400 * NS  # 2024-03-09 00:00 UTC
MAX_ZD = math.radians(40.0)
LAT_DEG = math.degrees(FAST_SITE.latitude)


def brute_force(target, start_ns, end_ns, max_zd):
    """Windows from the fast path sampled every second: (first, last) inside sample."""
    t = np.arange(start_ns, end_ns + 1, NS, dtype=np.int64)
    inside = A.observed(target, t, FAST_SITE, EOP, ATMOSPHERE)[1] <= max_zd
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    starts = [0] + list(edges + 1) if inside[0] else list(edges + 1)
    starts = [i for i in starts if inside[i]]
    ends = [i for i in list(edges) + [len(t) - 1] if inside[i]]
    return [(int(t[a]), int(t[b])) for a, b in zip(starts, ends)]


def meridian_ra(t_ns):
    return float(np.mod(erfa.era00(*A.utc_jd(np.int64(t_ns))) + FAST_SITE.longitude,
                        2 * math.pi))


@pytest.mark.parametrize("dec_deg, expect", [
    (25.6, 1),             # passes near the zenith: one window of about 5.5 h
    (LAT_DEG + 39.97, 1),  # just grazes the limit at transit: a window of a few minutes
    (LAT_DEG - 39.9, 1),
    (-30.0, 0),            # never within 40 deg of the zenith at FAST
])
def test_windows_match_brute_force(dec_deg, expect):
    target = A.Target(meridian_ra(DAY0_NS + DAY_NS // 2), math.radians(dec_deg))
    windows = A.windows_within(target, DAY0_NS, DAY0_NS + DAY_NS, FAST_SITE, EOP, ATMOSPHERE,
                               MAX_ZD)
    reference = brute_force(target, DAY0_NS, DAY0_NS + DAY_NS, MAX_ZD)
    assert len(windows) == len(reference) == expect
    for (s, e), (rs, re_) in zip(windows, reference):
        assert s <= e
        # Our edges are the true crossings; the 1 s samples are inside by up to 1 s.
        assert 0 <= rs - s <= NS and 0 <= e - re_ <= NS
        # And ERFA's full transform puts the edges on the limit (zd changes < 15 arcsec/s).
        _, zd_ref = atco13(target, np.array([s, e], dtype=np.int64))
        assert np.abs(zd_ref - MAX_ZD).max() < 15 * A.ARCSEC


def test_a_short_window_is_not_lost_between_coarse_samples():
    target = A.Target(meridian_ra(DAY0_NS + DAY_NS // 2), math.radians(LAT_DEG + 39.99))
    windows = A.windows_within(target, DAY0_NS, DAY0_NS + DAY_NS, FAST_SITE, EOP, ATMOSPHERE,
                               MAX_ZD, step_s=1800.0)
    assert len(windows) == 1
    s, e = windows[0]
    assert 0 < (e - s) / NS < 1800.0


def test_windows_open_at_the_span_ends():
    transit = DAY0_NS + DAY_NS // 2
    target = A.Target(meridian_ra(transit), math.radians(25.6))
    windows = A.windows_within(target, transit - 1800 * NS, transit + 1800 * NS,
                               FAST_SITE, EOP, ATMOSPHERE, MAX_ZD)
    assert windows == [(transit - 1800 * NS, transit + 1800 * NS)]
    # Circumpolar for a wide limit: the whole day.
    polar = A.Target(1.0, math.radians(80.0))
    assert A.windows_within(polar, DAY0_NS, DAY0_NS + DAY_NS, FAST_SITE, EOP, None,
                            math.radians(80.0)) == [(DAY0_NS, DAY0_NS + DAY_NS)]
