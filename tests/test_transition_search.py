"""The budget-split search of row transitions (scans.plan_transition) starts near the split of
an alike transition before it in the same map: fewer motion solves, the same durations. The
maps' transitions are searched as recorded from the planner (tests/recorded/transitions.json,
made by tests/record_problems.py), not planned again with the rest of the map."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.input.config import AxisLimits
from fastplan_cli.input.request import read_request
from fastplan_cli.plan import planner
from fastplan_cli.plan.timeline import FeedState
from fastplan_cli.sky import scans
from record_problems import series_target

ROOT = Path(__file__).resolve().parents[1]
RECORDED = ROOT / "tests" / "recorded" / "transitions.json"

SHAPE = ((0.0, 0.0205, -0.0028, -3.6e-7, -6e-9), (1.0347, 0.0033, -0.00046, 2.2e-6, 3.9e-8))


def _mirror(q):
    return tuple(-v for v in q)


def _backwards(q):
    d, v0, v1, a0, a1 = q
    return (-d, -v1, -v0, a1, a0)


@pytest.mark.parametrize("other", [
    SHAPE,
    (_mirror(SHAPE[0]), SHAPE[1]),
    (SHAPE[0], _mirror(SHAPE[1])),
    (_backwards(SHAPE[0]), _backwards(SHAPE[1])),
    (_mirror(_backwards(SHAPE[0])), _mirror(_backwards(SHAPE[1]))),
    ((0.0, 0.0207, -0.0029, 0.0, 0.0), (1.03, 0.0032, -0.00047, 2.2e-6, 0.0)),   # 1-3 % off
])
def test_alike_up_to_symmetry(other):
    assert scans.alike(other, SHAPE)


@pytest.mark.parametrize("other", [
    ((0.0, 0.025, -0.0028, 0.0, 0.0), SHAPE[1]),               # 20 % faster start
    (SHAPE[0], (1.2, 0.0033, -0.00046, 0.0, 0.0)),             # a longer step
    (_backwards(SHAPE[0]), SHAPE[1]),                          # only one axis run backwards
])
def test_not_alike(other):
    assert not scans.alike(other, SHAPE)
    assert not scans.alike(SHAPE, None)


@functools.cache
def _recorded() -> dict:
    """The maps' row-transition problems as the planner posed them (tests/record_problems.py:
    otf-ra with eight rows, basketweave and otf-dec, for a rigid cabin), in their order."""
    return json.loads(RECORDED.read_text())


def _problem(p: dict):
    start = FeedState(*(np.array([p["start"][k]]) for k in "pvaj"))
    return (start, series_target(p["target"]), AxisLimits(**p["limits"]), p["r"], p["what"],
            p["guess_s"])


def _search(name: str, monkeypatch, warm: bool):
    """The map's transitions searched in order, each handed the ones the planner handed it
    (``before``): their durations, end states and the synchronisation solves of the searches.
    ``warm=False``: no problem is alike another, the search over the whole range each time."""
    calls = {"n": 0}
    real = scans._sync_time

    def counted(*a):
        calls["n"] += 1
        return real(*a)

    monkeypatch.setattr(scans, "_sync_time", counted)
    if not warm:
        monkeypatch.setattr(scans, "alike", lambda shape, before, rel=0.02, backwards=True: False)
    made, out = [], []
    for p in _recorded()[name]:
        start, target, lim, r, what, guess_s = _problem(p)
        tr, T = scans.plan_transition(start, target, lim, r, what, guess_s,
                                      [made[i] for i in p["before"]])
        made.append(tr)
        out.append((T, start, target(T), lim, r))
    monkeypatch.undo()
    return out, calls["n"]


@pytest.fixture(scope="module")
def searched():
    """``searched(name, warm)``: :func:`_search` of a map's recorded problems, once per module
    (basketweave's warm search serves both tests below)."""
    done: dict = {}

    def get(name: str, warm: bool = True):
        if (name, warm) not in done:
            with pytest.MonkeyPatch.context() as mp:
                done[name, warm] = _search(name, mp, warm)
        return done[name, warm]

    return get


@pytest.mark.parametrize("name", ["otf-ra", "basketweave"])
def test_warm_start_solves_less_and_plans_as_short(name, searched):
    warm, n_warm = searched(name, warm=True)
    cold, n_cold = searched(name, warm=False)
    assert len(warm) == len(cold) >= 4
    assert n_warm < 0.8 * n_cold
    # No transition more than 0.1 % longer than with the search over the whole range (some
    # are shorter: the duration has several minima over the split).
    for (w, *_), (c, *_) in zip(warm, cold):
        assert w <= c * 1.001 + 1e-3


@pytest.mark.parametrize("name", ["otf-dec", "basketweave"])
def test_no_split_much_better_than_the_one_found(name, searched):
    """At each transition's final end state, a scan of 48 splits over the whole range finds
    no duration more than 0.1 % shorter than the planned one. (The duration has several
    minima over the split: a golden section over the whole range, as planned before, gave
    otf-dec's transitions 23.1 s where 20.7 s is possible.)"""
    found, _ = searched(name)
    # (otf-dec's second transition takes the first's solution: test_repeated_changes_...)
    assert len(found) >= 1
    for T, start, end, lim, r in found:
        _, xa, xb, ya, yb = scans._axes(start, end, r)
        scan = min(scans._sync_time(xa, xb, ya, yb, *scans._split_limits(lim, b, scans.SHRINK))
                   for b in np.linspace(1e-3, math.pi / 2 - 1e-3, 48))
        assert T <= scan * 1.001, (T, scan)


def test_time_reversed_problems_are_alike_only_when_asked():
    back = (_backwards(SHAPE[0]), _backwards(SHAPE[1]))
    assert scans.alike(back, SHAPE)
    assert not scans.alike(back, SHAPE, backwards=False)
    assert scans.alike((_mirror(SHAPE[0]), SHAPE[1]), SHAPE, backwards=False)


@pytest.mark.parametrize("vibration", ["off", "on"])
def test_repeated_changes_reuse_one_solution(vibration, monkeypatch, tmp_path):
    """An on/off of six cycles: its eleven changes alternate between two problems; each is
    searched once (plan_transition), the rest take its solution (observing._reused) and get
    its duration to the nanosecond. Fails when every change is searched."""
    from fastplan_cli.plan import observing

    text = (ROOT / "configs/requests/onoff.yaml").read_text().replace("cycles: 2", "cycles: 6")
    if vibration == "off":
        text = text.replace("config: fast", "config: fast\nvibration: off")
    path = tmp_path / "onoff6.yaml"
    path.write_text(text)
    real, searched = observing.plan_transition, []

    def counted(*a, **k):
        searched.append(1)
        return real(*a, **k)

    monkeypatch.setattr(observing, "plan_transition", counted)
    plan, _ = planner.build_plan(read_request(path), planner.Options(rate_hz=1))
    changes = [s for s in plan.segments if s.kind == "switch_focal"][1:]   # after the switch
    assert len(changes) == 11
    assert len(searched) <= 3
    slots = [s.end_ns - s.start_ns for s in changes]
    assert len(set(slots[0::2])) == 1 and len(set(slots[1::2])) == 1, slots
