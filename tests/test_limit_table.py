"""One limits table (input/limits.py) for the duration searches, the observations' own check
and the output check (issue 14): it holds every limit of the config under its config key, and
each of its rows binds in all three the same way."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from examples import GOLDEN_IERS
from fastplan_cli.errors import InfeasibleError
from fastplan_cli.input.config import load_config
from fastplan_cli.input.request import parse_request
from fastplan_cli.plan import checks
from fastplan_cli.plan.planner import Options, build_plan, setpoints
from fastplan_cli.plan.stages import check_observation, mechanism_peak

REQUEST = """\
version: 1
rate: 1 Hz
observations:
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:10:00Z
    duration: 60 s
"""

_FIELD = {"rate": "speed", "acceleration": "acceleration", "jerk": "jerk"}


def with_limit(config, source: str, value: float):
    """``config`` with the limit at config key ``source`` set to ``value`` (SI)."""
    head, _, name = source.partition(".")
    if head in ("cabin", "ab_rotator", "multibeam"):
        mech = getattr(config, head)
        if name in ("max_tilt", "range"):
            mech = replace(mech, range=value)
        else:
            mech = replace(mech, limits=replace(mech.limits, **{_FIELD[name]: value}))
        return replace(config, **{head: mech})
    if head == "winch":
        return replace(config, winch=replace(config.winch, **{name: value}))
    if head == "feed_limits":
        kind, q = name.split(".")
        return replace(config, feed_limits={**config.feed_limits,
                                            kind: replace(config.feed_limits[kind], **{q: value})})
    if head == "cable_robot":
        return replace(config, **{name: value})
    assert source == "reflector.max_zenith_angle", source
    return replace(config, max_zenith_angle=value)


def test_every_limit_of_the_config_is_one_row_under_its_key():
    config = load_config("fast")
    table = config.limit_table
    limits = config.to_json()["limits"]
    expected = {f"feed_limits.{k}.{q}": v for k, d in limits["feed"].items()
                for q, v in d.items()}
    for mech in ("cabin", "ab_rotator", "multibeam", "winch"):
        expected.update({f"{mech}.{q.replace('speed', 'rate')}": v
                         for q, v in limits[mech].items()})
    expected.update({"reflector.max_zenith_angle": config.max_zenith_angle,
                     "cable_robot.tension_min": config.tension_min,
                     "cable_robot.tension_max": config.tension_max})
    got = {}
    for row in table:
        got.setdefault(row.source, set()).add(row.limit)
    assert set(got) == set(expected)
    for key, value in expected.items():
        assert got[key] == {value}, key
    # A changed limit changes its rows and no other.
    for key in expected:
        changed = with_limit(config, key, 0.123)
        for a, b in zip(table, changed.limit_table):
            assert b.limit == (0.123 if a.source == key else a.limit), (key, a.source)


@pytest.fixture(scope="module")
def planned():
    req = parse_request(REQUEST.encode(), "r.yaml")
    plan, res = build_plan(req, Options(rate_hz=1, iers=GOLDEN_IERS))
    k = next(i for i, s in enumerate(plan.segments) if s.kind == "observe")
    before = replace(plan, segments=plan.segments[:k])     # the switch from park, the start
    t = np.arange(before.start_ns, before.end_ns, 250_000_000, dtype=np.int64)
    return res, before, plan.segments[k], t


def _reported(found, row) -> bool:
    return any(v.quantity == row.quantity and
               (v.mechanism == row.mechanism or
                (row.per_rope and v.mechanism.startswith(row.mechanism + " ")))
               for v in found)


def test_search_and_output_check_bind_on_the_same_rows(planned):
    """Each derived row, set below what the switch from park reaches, makes the duration
    search ask for a stretch of that mechanism (or report its range) and the output check
    report it."""
    res, before, _, t = planned
    config, rule = res.config, res.rule
    sp = setpoints(before, config, t, rule)
    fs = _feed(before, t)
    base = checks.violations(sp, config)
    assert not base
    peak0, ranges0 = mechanism_peak(fs, config, rule)
    assert peak0.factor <= 1.0 and not ranges0
    for row in config.limit_table.derived():
        reached = _peak(sp, config, row)
        assert reached > 0.0, row.key
        lowered = with_limit(config, row.source, 0.5 * reached)
        assert _reported(checks.violations(sp, lowered), row), row.key
        peak, ranges = mechanism_peak(fs, lowered, rule)
        if row.power == 0:
            assert any(r[:2] == row.key for r in ranges), row.key
        else:
            # (both A-B axes share their limits: the one further over asks)
            sharing = {r.mechanism for r in config.limit_table if r.source == row.source}
            assert peak.mechanism in sharing and peak.factor > 1.0, (row.key, peak)


def test_the_observation_check_binds_on_the_table_rows(planned):
    res, _, observe, _ = planned
    config, rule = res.config, res.rule
    check_observation(observe.feed, observe.start_ns, observe.end_ns, config, "crab", rule)
    t = np.linspace(observe.start_ns, observe.end_ns, 7).round().astype(np.int64)
    sp = setpoints_of(observe, res, t)
    rows = list(config.limit_table.derived()) + list(config.limit_table.feed("observe"))
    for row in rows:
        reached = _peak(sp, config, row)
        if reached == 0.0:
            continue
        lowered = with_limit(config, row.source, 0.2 * reached)
        with pytest.raises(InfeasibleError) as info:
            check_observation(observe.feed, observe.start_ns, observe.end_ns, lowered, "crab",
                              rule)
        assert row.source in str(info.value) and row.quantity in str(info.value), row.key


def setpoints_of(seg, res, t):
    from fastplan_cli.plan.timeline import Plan
    return setpoints(Plan((seg,), 250_000_000, {}), res.config, t, res.rule)


def _feed(plan, t):
    """The feed states of ``plan`` at ``t``, segment by segment."""
    from fastplan_cli.plan.timeline import FeedState
    idx = plan.segment_index(t)
    parts = [plan.segments[k].feed.at(t[idx == k]) for k in np.unique(idx)]
    return FeedState(*(np.concatenate([getattr(f, q) for f in parts]) for q in "pvaj"))


def _peak(sp, config, row) -> float:
    from fastplan_cli.input import limits
    if row.feed_set is not None:
        return float(np.max(np.linalg.norm((sp.v, sp.a, sp.j)[row.power - 1], axis=1)))
    v = limits.values(sp.cabin_omega, sp.cabin_tilt, sp.ab, sp.winch, sp.multibeam)[row.key]
    return float(np.nanmax(np.abs(v)))
