"""Reference tests against Ruckig (test-only dependency, state-to-state calls only).

Durations are compared in seconds: the time-optimal duration must be at most 1.0001 x Ruckig's
and never shorter by more than 1e-9 s; synchronised durations and the durations Ruckig picks
when asked for a minimum duration (which skips its blocked intervals) must agree to 1e-6
relative.
"""

import numpy as np
import pytest

from fastplan_cli.motion import Limits, State, min_time, synchronise

from .conftest import FULL

ruckig = pytest.importorskip("ruckig")

N_CASES = 10_000 if FULL else 300


def _ruckig(starts, targets, lims, minimum_duration=None):
    n = len(starts)
    otg, inp, traj = ruckig.Ruckig(n), ruckig.InputParameter(n), ruckig.Trajectory(n)
    inp.current_position = [s.p for s in starts]
    inp.current_velocity = [s.v for s in starts]
    inp.current_acceleration = [s.a for s in starts]
    inp.target_position = [t.p for t in targets]
    inp.target_velocity = [t.v for t in targets]
    inp.target_acceleration = [t.a for t in targets]
    inp.max_velocity = [lm.v_max for lm in lims]
    inp.max_acceleration = [lm.a_max for lm in lims]
    inp.max_jerk = [lm.j_max for lm in lims]
    if minimum_duration is not None:
        inp.minimum_duration = minimum_duration
    try:
        result = otg.calculate(inp, traj)
    except ValueError:
        # Ruckig's Python binding raises for error codes it does not enumerate (e.g. -101, an
        # internal synchronisation failure); such rare cases are skipped and counted.
        return None
    return traj if result == ruckig.Result.Working else None


def _case(rng):
    lim = Limits(rng.uniform(0.05, 0.4), rng.uniform(0.01, 0.025), rng.uniform(0.001, 0.02))
    scale = rng.choice([1e-3, 1.0, 100.0, 300.0])

    def st(target):
        while True:
            v = rng.uniform(-1, 1) * lim.v_max * (rng.random() < 0.8)
            a = rng.uniform(-1, 1) * lim.a_max * (rng.random() < 0.8)
            b = a * abs(a) / (2 * lim.j_max)
            if abs(v + b) <= lim.v_max and (not target or abs(v - b) <= lim.v_max):
                return State(rng.uniform(-scale, scale), v, a)

    return st(False), st(True), lim


def test_time_optimal_duration_matches_ruckig():
    rng = np.random.default_rng(20200917)
    worst = 0.0
    n_blocked = 0
    for _ in range(N_CASES):
        s, t, lim = _case(rng)
        traj = _ruckig([s], [t], [lim])
        assert traj is not None
        plan = min_time(s, t, lim)
        T, R = plan.profile.duration, traj.duration
        assert T <= R * 1.0001 + 1e-12 and T >= R - 1e-9, (s, t, lim, T, R)
        worst = max(worst, abs(T - R) / max(R, 1e-9))
        for lo, hi in plan.block.blocked:
            n_blocked += 1
            for q in (0.5 * (lo + hi), hi * (1 + 1e-6)):
                R2 = _ruckig([s], [t], [lim], minimum_duration=q).duration
                mine = plan.block.next_reachable(q)
                assert abs(R2 - mine) <= 1e-6 * (1 + mine), (s, t, lim, q, R2, plan.block)
    assert worst < 1e-9
    # Blocked intervals are a rare but real feature of non-zero boundary states.
    assert n_blocked > 0


def test_synchronised_duration_matches_ruckig():
    rng = np.random.default_rng(1010)
    skipped = 0
    n_cases = N_CASES // 10
    for _ in range(n_cases):
        n = int(rng.integers(2, 5))
        cases = [_case(rng) for _ in range(n)]
        starts, targets, lims = zip(*cases)
        traj = _ruckig(starts, targets, lims)
        if traj is None:
            skipped += 1
            continue
        sp = synchronise(starts, targets, lims)
        assert abs(sp.duration_s - traj.duration) <= 1e-6 * traj.duration + 1e-9
        for plan, t in zip(sp.plans, targets):
            e = plan.profile.end
            assert abs(e.p - t.p) <= 1e-9 and abs(e.v - t.v) <= 1e-9 and abs(e.a - t.a) <= 1e-9
    assert skipped <= max(1, n_cases // 100)
