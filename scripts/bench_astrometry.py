"""Benchmark: the fast observed path of fastplan_cli.sky.astrometry against ERFA's atco13.

Prints the median time per sample of the fast path (including the per-span preparation) and of
erfa.atco13 on the same N samples, their ratio (target >= 50) and the largest great-circle
separation between the two (target <= 0.05 arcsec). A report, not a timed test.

    python scripts/bench_astrometry.py            # N = 36000 samples (1 h at 10 Hz), 5 repeats
    python scripts/bench_astrometry.py --quick    # N = 3600, 1 repeat of atco13
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import erfa
import numpy as np

from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import NS

SITE = A.Site(math.radians(106.856594), math.radians(25.652939), 1110.0)
EOP = A.EarthOrientation(-0.3217, 0.231 * A.ARCSEC, 0.367 * A.ARCSEC, "benchmark values")
ATMOSPHERE = A.Atmosphere(888.0, 15.0, 0.8)
T0_NS = 1_710_000_000 * NS  # 2024-03-09 16:00 UTC


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 3600 and one atco13 run")
    parser.add_argument("-n", type=int, default=None, help="number of samples (10 Hz)")
    args = parser.parse_args(argv)
    n = args.n or (3600 if args.quick else 36000)
    repeats_fast, repeats_ref = (3, 1) if args.quick else (15, 5)

    t = T0_NS + np.arange(n, dtype=np.int64) * (NS // 10)
    u1, u2 = A.utc_jd(t)
    meridian = float(np.mod(erfa.era00(u1[0], u2[0]) + SITE.longitude, 2 * math.pi))
    target = A.Target(meridian, SITE.latitude + math.radians(0.5))

    def fast():
        return A.observed(target, t, SITE, EOP, ATMOSPHERE)

    def reference():
        out = erfa.atco13(*target.at_j2000(), u1, u2, EOP.dut1_s, SITE.longitude,
                          SITE.latitude, SITE.height, EOP.xp_rad, EOP.yp_rad,
                          ATMOSPHERE.pressure_hpa, ATMOSPHERE.temperature_c,
                          ATMOSPHERE.humidity, ATMOSPHERE.wavelength_um)
        return out[0], out[1]

    fast()  # warm-up (imports, caches of numpy)
    t_fast = _median_time(fast, repeats_fast)
    t_ref = _median_time(reference, repeats_ref)
    az, zd = fast()
    az_ref, zd_ref = reference()
    s1, s2 = A.direction(az, zd), A.direction(az_ref, zd_ref)
    sep = np.arctan2(np.linalg.norm(np.cross(s1, s2, axis=0), axis=0), np.sum(s1 * s2, axis=0))

    print(f"samples: {n} (10 Hz from 2024-03-09 16:00 UTC, target 0.5 deg from the zenith)")
    print(f"fast path: {t_fast / n * 1e6:8.3f} us/sample (median of {repeats_fast})")
    print(f"atco13:    {t_ref / n * 1e6:8.3f} us/sample (median of {repeats_ref})")
    print(f"ratio:     {t_ref / t_fast:8.1f} x (target >= 50)")
    print(f"max separation: {sep.max() / A.ARCSEC:.6f} arcsec (target <= 0.05)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
