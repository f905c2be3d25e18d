"""Transition segments between OTF rows: ours against the rest-to-rest floor, the paper's
Eqs. (17)-(20) and FAST's operational row switches, for RA and Dec maps at FAST's usual
settings. Prints a table; ``--quick`` plans fewer maps (used by a smoke test); ``--random N``
instead prints ours / floor per pattern over N seeded random maps.

    python scripts/transitions.py
    python scripts/transitions.py --random 40 --seed 21

The floor is a rest-to-rest move over the sky-relative distance from the end of one row to the
start of the next, at the same acceleration and jerk limits (config feed_limits.transition).
The paper's Eqs. (17)-(20) are empirical FAST regressions with garbled units; they are
evaluated here as printed (V in mm/s, A in mm/s^2), with V_m and V_m-inv taken as the feed's
speed at the end of one row and the start of the next in our own plan, as a reference only.
FAST's operational switches: 90 s (RA rows) and 54 s (Dec rows) for MultiBeamOTF; 18 s and
12 x spacing-in-arcmin s for single-beam OTF.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fastplan_cli.sky import scans  # noqa: E402
from fastplan_cli.plan.planner import Options, build_plan  # noqa: E402
from fastplan_cli.input.request import parse_request  # noqa: E402

MAPS = [  # (label, direction, spacing arcmin, FAST's operational switch s)
    ("MultiBeamOTF RA", "ra", 21.66, 90.0),
    ("MultiBeamOTF Dec", "dec", 21.66, 54.0),
    ("single-beam RA 1'", "ra", 1.0, 18.0),
    ("single-beam Dec 1'", "dec", 1.0, 18.0),
    ("single-beam RA 3'", "ra", 3.0, 36.0),
    ("single-beam Dec 3'", "dec", 3.0, 36.0),
]


def request(direction, spacing, rows, length_arcmin, speed=15.0, pattern="zigzag",
            target='{ra: "05h34m31.94s", dec: "+22d00m52.2s"}', start="2026-12-13T16:00:00Z"):
    # For a rigid cabin: shaping against the suspension (issue 13) is scripts/vibration.py's.
    return f"""version: 1
rate: 1 Hz
vibration: off
observations:
  - name: map
    mode: otf
    target: {target}
    start: {start}
    scan: {{direction: {direction}, speed: {speed} arcsec/s, length: {length_arcmin} arcmin, rows: {rows}, spacing: {spacing} arcmin, pattern: {pattern}}}
"""


def paper_t2(vm_mm_s: float, vminv_mm_s: float, a_mm_s2: float) -> float:
    t3 = 2 * vm_mm_s / a_mm_s2 + 2 * vminv_mm_s / a_mm_s2           # Eq. (17)
    v_dec = 60.0 / t3                                                # Eq. (18)
    v_d = 0.008 * v_dec**2 + 0.292 * v_dec + 10.19                   # Eq. (19)
    b = 2 * a_mm_s2 * t3 + 8 * v_d                                   # Eq. (20)
    return (b + math.sqrt(b * b - 4 * (a_mm_s2 * t3) ** 2)) / (2 * a_mm_s2)


def measure(direction, spacing, rows, length):
    ours, floors, papers = transitions(request(direction, spacing, rows, length))
    row_s = length * 60 / 15.0
    return float(np.mean(ours)), float(np.mean(floors)), float(np.mean(papers)), row_s


def transitions(text):
    """Each transition of the map ``text``: ours, the floor and the paper's t2 (s)."""
    plan, res = build_plan(parse_request(text.encode(), "map.yaml"), Options(rate_hz=1))
    lim = res.config.feed_limits["transition"]
    segs = plan.segments
    ours, floors, papers = [], [], []
    for i, s in enumerate(segs):
        if s.kind != "transition":
            continue
        prev, nxt = segs[i - 1], segs[i + 1]
        (ra1,), (de1,) = prev.sky.at(np.array([prev.end_ns]))
        (ra2,), (de2,) = nxt.sky.at(np.array([nxt.start_ns]))
        ang = math.acos(min(1.0, math.sin(de1) * math.sin(de2) + math.cos(de1) * math.cos(de2)
                            * math.cos(ra1 - ra2)))
        floors.append(scans.floor_duration(ang * res.config.focal_surface_radius, lim))
        ours.append(s.duration_s)
        v1 = np.linalg.norm(prev.feed.at(np.array([prev.end_ns])).v) * 1e3
        v2 = np.linalg.norm(nxt.feed.at(np.array([nxt.start_ns])).v) * 1e3
        papers.append(paper_t2(v1, v2, lim.acceleration * 1e3))
    return ours, floors, papers


SITE_LON_DEG = 106.856594


def random_maps(seed: int, count: int):
    """``count`` seeded random maps (pattern, request text): RA or Dec rows, zigzag or raster,
    3 rows of 2-30 arcmin at 5-40 arcsec/s, 0.5-22 arcmin apart, of a field within an hour of
    the meridian and within 31 deg of the zenith at a random time of 2026-12-13."""
    import datetime as dt
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        direction, pattern = rng.choice(["ra", "dec"]), rng.choice(["zigzag", "raster"])
        t = float(rng.uniform(0, 86400 - 3600))
        gmst = 280.46061837 + 360.98564736629 * (2461387.5 + t / 86400 - 2451545.0)
        ra = (gmst + SITE_LON_DEG - 15 * rng.uniform(-1, 1)) % 360
        start = (dt.datetime(2026, 12, 13, tzinfo=dt.timezone.utc) + dt.timedelta(seconds=t))
        text = request(direction, f"{rng.uniform(0.5, 22):.2f}", 3, f"{rng.uniform(2, 30):.2f}",
                       f"{rng.uniform(5, 40):.1f}", pattern,
                       f"{{ra: {ra:.4f} deg, dec: {rng.uniform(-5, 56):.4f} deg}}",
                       start.strftime("%Y-%m-%dT%H:%M:%SZ"))
        out.append((f"{direction} {pattern}", text))
    return out


def survey(seed: int, count: int):
    """Ours / floor over random maps, per pattern and for the flyback of rasters alone."""
    from fastplan_cli.errors import InfeasibleError
    ratios: dict[str, list[float]] = {}
    for pattern, text in random_maps(seed, count):
        try:
            ours, floors, _ = transitions(text)
        except InfeasibleError:
            continue
        for k, (o, f) in enumerate(zip(ours, floors)):
            ratios.setdefault(pattern, []).append(o / f)
    print(f"{'pattern':14s} {'n':>4s} {'median':>7s} {'min':>6s} {'max':>6s}   (ours / floor)")
    every = []
    for pattern in sorted(ratios):
        r = np.array(ratios[pattern])
        every += r.tolist()
        print(f"{pattern:14s} {r.size:4d} {np.median(r):7.3f} {r.min():6.3f} {r.max():6.3f}")
    r = np.array(every)
    print(f"{'all':14s} {r.size:4d} {np.median(r):7.3f} {r.min():6.3f} {r.max():6.3f}")


def efficiency(rows, row_s, switch_s):
    return rows * row_s / (rows * row_s + (rows - 1) * switch_s)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two maps only")
    ap.add_argument("--random", type=int, default=0, metavar="N",
                    help="instead: ours / floor over N seeded random 3-row maps")
    ap.add_argument("--seed", type=int, default=21)
    args = ap.parse_args(argv)
    if args.random:
        survey(args.seed, args.random)
        return
    maps = MAPS[:2] if args.quick else MAPS
    rows, length = 3, 30
    print(f"{'map':22s} {'ours s':>8s} {'floor s':>8s} {'ours/floor':>10s} {'paper s':>8s} "
          f"{'FAST s':>7s} {'eff ours':>8s} {'eff FAST':>8s} {'eff paper':>9s}")
    for label, direction, spacing, fast in maps:
        ours, floor, paper, row_s = measure(direction, spacing, rows, length)
        print(f"{label:22s} {ours:8.2f} {floor:8.2f} {ours / floor:10.3f} {paper:8.2f} "
              f"{fast:7.1f} {efficiency(rows, row_s, ours):8.3f} "
              f"{efficiency(rows, row_s, fast):8.3f} {efficiency(rows, row_s, paper):9.3f}")
    print(f"(rows of {length} arcmin at 15 arcsec/s = {length * 4:.0f} s, {rows} rows per map; "
          "efficiency = observing time / (observing + transitions))")


if __name__ == "__main__":
    main()
