"""Benchmark the motion profile engine: solve time per profile (median) and evaluation throughput.

Reports only; not a timed test. ``--quick`` runs a handful of cases (used by the test suite).

    /work/venv/bin/python scripts/bench_motion.py [--quick] [--cases N] [--seed S]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from fastplan_cli.motion import (Limits, PathGeometry, State, fixed_duration, min_time,
                                 paper_min_time, path_min_time, synchronise,
                                 velocity_fixed_duration)


def _case(rng):
    lim = Limits(rng.uniform(0.05, 0.4), rng.uniform(0.01, 0.025), rng.uniform(0.001, 0.02))

    def st(target):
        while True:
            v = rng.uniform(-1, 1) * lim.v_max * (rng.random() < 0.7)
            a = rng.uniform(-1, 1) * lim.a_max * (rng.random() < 0.7)
            b = a * abs(a) / (2 * lim.j_max)
            if abs(v + b) <= lim.v_max and (not target or abs(v - b) <= lim.v_max):
                return State(rng.uniform(-200, 200), v, a)

    return st(False), st(True), lim


def _median_ms(fn, cases):
    times = []
    for c in cases:
        t0 = time.perf_counter()
        fn(*c)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few cases only")
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    n = 5 if args.quick else args.cases
    rng = np.random.default_rng(args.seed)
    cases = [_case(rng) for _ in range(n)]
    rest = [(State(c[0].p, 0, 0), State(c[1].p, 0, 0), c[2]) for c in cases]
    plans = [min_time(*c) for c in cases]
    rows = [
        ("time-optimal", _median_ms(min_time, cases)),
        ("fixed duration (1.3 T_min)", _median_ms(
            lambda s, t, lm, p: fixed_duration(s, t, lm, p.block.next_reachable(1.3 * p.block.t_min + 1)),
            [c + (p,) for c, p in zip(cases, plans)])),
        ("paper shape (rest to rest)", _median_ms(paper_min_time, rest)),
        ("velocity interface, fixed", _median_ms(
            lambda s, t, lm: velocity_fixed_duration(s, t.v, t.a, lm, 60.0), cases)),
        ("synchronise 3 axes", _median_ms(
            lambda *cs: synchronise(*zip(*cs)), [cases[i:i + 3] for i in range(0, n - 2, 3)] or [cases[:1]])),
        ("path form (k = 1/162.15 m)", _median_ms(
            lambda s, t, lm: path_min_time(PathGeometry(abs(t.p - s.p) + 1, 1 / 162.15), lm),
            cases[: max(3, n // 10)])),
    ]
    print(f"motion benchmark: {n} cases, seed {args.seed}")
    for name, ms in rows:
        print(f"  {name:32s} median {ms:8.3f} ms per profile")
    prof = plans[0].profile
    t = np.linspace(0.0, prof.duration, 20_000 if args.quick else 1_000_000)
    reps = 3 if args.quick else 10
    t0 = time.perf_counter()
    for _ in range(reps):
        prof.at(t)
    dt = (time.perf_counter() - t0) / reps
    print(f"  evaluation: {t.size / dt:,.0f} samples/s ({prof.j.size} phases, {t.size} samples)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
