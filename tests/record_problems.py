"""Record the row-transition problems of the bundled maps for tests/test_transition_search.py.

    python tests/record_problems.py        # rewrites tests/recorded/transitions.json

Each map is planned as tests/test_transition_search.py used to plan it (at 1 Hz, the
default IERS source, ``vibration: off``; otf-ra with eight rows) with
``observing.plan_transition`` watched. Every call is recorded with what it was given: the
feed's start state, the limits, the focal radius, the first guess, which earlier calls'
transitions it was handed as ``before`` (the map's latest, newest first), and the moving
target ``target(T)`` (the next row's start state when the transition takes T s) as Chebyshev
series of its position, velocity, acceleration and jerk over ``0 <= T <= span_s``, fitted at
SERIES_DEGREE + 1 Chebyshev points and checked against the target itself in between (to
1e-10 m, m/s, m/s^2: the scatter of the target's own local fits, far below the 2 % at which
:func:`scans.alike` tells problems apart).
``planned_s`` is the duration the planner found, for reference.

The tests then solve the problems themselves: a map's worth of the transition search in a
few seconds, where planning the map cost tens (its sky paths, the stretch for the cabin and
the A-B rotator, the setpoints). Re-record when the planner poses its transitions
differently; the tests check the search, so older problems stay valid problems.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from numpy.polynomial import chebyshev as C

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "recorded" / "transitions.json"
SERIES_DEGREE = 12
MAPS = {"otf-ra": {"rows: 4": "rows: 8"}, "basketweave": {}, "otf-dec": {}}


def map_request(name: str) -> str:
    """The example, for a rigid cabin (the warm start is a property of the split search,
    which shaping's own solves would dilute), otf-ra with eight rows (as in a night's maps)
    so that most transitions have an alike one before them."""
    text = (ROOT / "configs" / "requests" / f"{name}.yaml").read_text()
    for old, new in MAPS[name].items():
        assert old in text, (name, old)
        text = text.replace(old, new)
    return text.replace("version: 1\n", "version: 1\nvibration: off\n", 1)


def _series(target, span_s: float) -> dict:
    x = np.cos(np.pi * (np.arange(SERIES_DEGREE + 1) + 0.5) / (SERIES_DEGREE + 1))
    T = 0.5 * span_s * (x + 1.0)
    states = [target(float(t)) for t in T]
    out = {"span_s": span_s}
    for k in "pvaj":
        values = np.array([getattr(s, k)[0] for s in states])             # (n, 3)
        coef = C.chebfit(x, values, SERIES_DEGREE)                         # (n, 3)
        out[k] = coef.T.tolist()
    # Checked between the fitting points.
    for t in np.linspace(0.0, span_s, 37)[1:-1]:
        s, f = target(float(t)), series_target(out)(float(t))
        # (the target's own states are local fits of the sky path, scattered about 5e-11 in
        # each: the series follows them to that, whatever its degree)
        for k, tol in zip("pvaj", (1e-10, 1e-10, 2e-10, 2e-9)):
            err = float(np.max(np.abs(getattr(s, k) - getattr(f, k))))
            assert err <= tol, (k, t, err)
    return out


def series_target(series: dict):
    """``target(T)`` of a recorded problem: the feed state (arrays of length 1)."""
    from fastplan_cli.plan.timeline import FeedState
    span = series["span_s"]
    coef = {k: np.array(series[k]).T for k in "pvaj"}

    def target(T: float) -> FeedState:
        if not -1e-9 <= T <= span * (1 + 1e-9):
            raise ValueError(f"T = {T} s is outside the recorded span 0-{span} s")
        x = 2.0 * T / span - 1.0
        return FeedState(*(C.chebval(x, coef[k])[None, :] for k in "pvaj"))

    return target


def record(name: str) -> list[dict]:
    from fastplan_cli.input.request import parse_request
    from fastplan_cli.plan import observing, planner

    real = observing.plan_transition
    calls: list[dict] = []
    made: list = []

    def watched(start, target, lim, r, what, guess_s, before=()):
        tr, T = real(start, target, lim, r, what, guess_s, before)
        calls.append({
            "what": what,
            "start": {k: getattr(start, k)[0].tolist() for k in "pvaj"},
            "limits": {"speed": lim.speed, "acceleration": lim.acceleration,
                       "jerk": lim.jerk},
            "r": r, "guess_s": guess_s,
            "before": [next(i for i, m in enumerate(made) if m is b) for b in before],
            # (the searches ask for T up to a few times the duration they settle on)
            "target": _series(target, math.ceil(max(60.0, 4.0 * T))),
            "planned_s": T})
        made.append(tr)
        return tr, T

    observing.plan_transition = watched
    try:
        planner.build_plan(parse_request(map_request(name).encode(), f"{name}.yaml"),
                           planner.Options(rate_hz=1))
    finally:
        observing.plan_transition = real
    return calls


def replayed(problems: list[dict]) -> list[float]:
    """The durations the search finds for recorded problems, each handed the transitions of
    the ones it was handed when recorded."""
    from fastplan_cli.input.config import AxisLimits
    from fastplan_cli.plan.timeline import FeedState
    from fastplan_cli.sky import scans
    made, out = [], []
    for p in problems:
        start = FeedState(*(np.array([p["start"][k]]) for k in "pvaj"))
        tr, T = scans.plan_transition(start, series_target(p["target"]),
                                      AxisLimits(**p["limits"]), p["r"], p["what"],
                                      p["guess_s"], [made[i] for i in p["before"]])
        made.append(tr)
        out.append(T)
    return out


def main() -> None:
    from fastplan_cli.sky.scans import SETTLE_TOL_S
    out = {name: record(name) for name in MAPS}
    for name, problems in out.items():
        # The series pose the planner's problems: the search finds the planner's durations
        # (to the tolerance it settles them to).
        for T, p in zip(replayed(problems), problems):
            assert abs(T - p["planned_s"]) <= SETTLE_TOL_S, (name, p["what"], T)
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{OUT}: " + ", ".join(f"{n} {len(p)} transitions" for n, p in out.items()))


if __name__ == "__main__":
    main()
