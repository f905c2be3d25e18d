"""A plan is data (issue 14): its segments' evaluators are frozen values, so a plan can be
pickled, compared and printed, and a plan read back from a pickle writes the same setpoints."""

from __future__ import annotations

import dataclasses
import pickle
import types

import numpy as np
import pytest

from examples import GOLDEN_IERS, MIXED_REQUEST
from fastplan_cli.input.request import parse_request
from fastplan_cli.plan import evaluators
from fastplan_cli.plan.planner import Options, build_plan, setpoints

DRIFT = """\
version: 1
rate: 1 Hz
observations:
  - name: drift-src
    mode: drift
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
    duration: 60 s
"""


@pytest.fixture(scope="module")
def plans():
    """The mixed request (on/off, park, two-row map) and a drift, each planned twice."""
    out = {}
    for name, text in (("mixed", MIXED_REQUEST), ("drift", DRIFT)):
        req = parse_request(text.encode(), f"{name}.yaml")
        out[name] = [build_plan(req, Options(rate_hz=1, iers=GOLDEN_IERS)) for _ in range(2)]
    return out


def _evaluators(plan):
    for seg in plan.segments:
        for what in ("feed", "multibeam", "sky"):
            ev = getattr(seg, what)
            if ev is not None:
                yield seg, what, ev


def _samples(plan, res):
    first, n = plan.grid()
    return setpoints(plan, res.config, first + np.arange(n, dtype=np.int64) * plan.period_ns,
                     res.rule)


def _equal_setpoints(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)


@pytest.mark.parametrize("name", ["mixed", "drift"])
def test_every_evaluator_is_a_frozen_value(plans, name):
    plan, _ = plans[name][0]
    kinds = set()
    for seg, what, ev in _evaluators(plan):
        assert not isinstance(ev, (types.FunctionType, types.MethodType, types.LambdaType)), \
            (seg.kind, what)
        assert dataclasses.is_dataclass(ev) and type(ev).__dataclass_params__.frozen, \
            (seg.kind, what, type(ev))
        assert type(ev).__module__ == evaluators.__name__
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(ev, dataclasses.fields(ev)[0].name, None)
        text = repr(ev)
        assert text.startswith(type(ev).__name__ + "(") and len(text) < 300, text
        kinds.add(type(ev).__name__)
    expected = {"mixed": {"Rest", "PathMove", "TimeWarp", "SkyFeed", "PlaneMove",
                          "ConstantAngle", "AlongLine"},
                "drift": {"Rest", "FixedDirection", "ConstantAngle"}}[name]
    assert expected <= kinds, kinds


@pytest.mark.parametrize("name", ["mixed", "drift"])
def test_a_pickled_plan_writes_the_same_setpoints(plans, name):
    plan, res = plans[name][0]
    back = pickle.loads(pickle.dumps(plan))
    assert [(s.kind, s.start_ns, s.end_ns) for s in back.segments] == \
        [(s.kind, s.start_ns, s.end_ns) for s in plan.segments]
    _equal_setpoints(_samples(plan, res), _samples(back, res))


@pytest.mark.parametrize("name", ["mixed", "drift"])
def test_the_same_request_gives_the_same_plan_data(plans, name):
    (a, _), (b, _) = plans[name]
    assert pickle.dumps(a.segments) == pickle.dumps(b.segments)


def test_shifted_evaluators_do_not_nest_and_see_the_original_times():
    from fastplan_cli import motion
    prof = motion.rest_to_rest(1.0, motion.Limits(1.0, 1.0, 1.0))
    move = evaluators.AngleMove(prof, 1_000_000_000)
    once = evaluators.shifted(move, 500_000_000)
    twice = evaluators.shifted(once, 250_000_000)
    assert evaluators.shifted(move, 0) is move
    assert isinstance(twice, evaluators.Shifted) and twice.inner is move
    assert twice.dt_ns == 750_000_000
    t = np.linspace(0, 6e9, 13).astype(np.int64)
    got, want = twice.at(t), move.at(t - 750_000_000)
    np.testing.assert_array_equal(got.angle, want.angle)
    assert np.ptp(got.angle) > 0.5


def test_every_segment_is_of_a_kind_with_a_config_limit_set(plans):
    from fastplan_cli.input.config import SEGMENT_LIMIT_KINDS
    from fastplan_cli.plan.timeline import LIMIT_SET, SEGMENT_KINDS
    assert set(LIMIT_SET.values()) == set(SEGMENT_LIMIT_KINDS)
    kinds = set()
    for name in ("mixed", "drift"):
        plan, res = plans[name][0]
        for seg in plan.segments:
            assert seg.kind in SEGMENT_KINDS and seg.limits == LIMIT_SET[seg.kind]
            assert res.config.feed_limits[seg.limits] is not None
            kinds.add(seg.kind)
    assert {"observe", "start", "termination", "switch_focal", "transition"} <= kinds


def test_each_drawing_colours_every_segment_kind():
    from fastplan_cli.output import foxglove
    from fastplan_cli.plan.timeline import SEGMENT_KINDS
    from fastplan_cli.report import plot
    assert set(foxglove.SEGMENT_COLORS) == set(SEGMENT_KINDS)
    assert set(plot.SEGMENT_SHADES) == set(SEGMENT_KINDS)
