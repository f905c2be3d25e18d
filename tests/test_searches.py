"""The two searches this planner's speed rests on, on problems made up to test them: the
shaper search's early stop (plan/vibration.choose, ``stall``) and the stretch search
(plan/stages.Stretch)."""

import math

import numpy as np
import pytest

from fastplan_cli.plan import stages, vibration
from fastplan_cli.plan.timeline import Segment


def _segment(duration_s: float) -> Segment:
    return Segment(kind="switch_focal", observation="x", start_ns=0,
                   end_ns=round(duration_s * 1e9), feed=None, multibeam=None)


def _choose(floor: float, stall: bool):
    """choose() where every candidate's own oscillation is removed but ``floor`` (in units of
    the budget) is left whatever the shaper: the part shaping cannot remove. Returns the
    number of candidates judged on their traces and the outcome."""
    model = vibration.Model.build(0.12, 0.2, 0.004, 1e-3)
    z_unit = np.zeros((model.band.f_hz.size, 3), dtype=complex)
    z_unit[:, 0] = 1.0
    rigid_tr = vibration.Trace(np.array([0.0, 10.0]), np.zeros((2, 3)), z=100.0 * z_unit)
    judged = []

    def excess(T, z):
        # the rigid segment's state counts fully, a shaped one's (z == 0) leaves the floor
        amp = np.abs(np.asarray(z)[..., 0]).max(axis=-1) / 100.0
        return np.where(amp > 0, amp * 100.0, 0.0) + (amp == 0) * floor

    def build(cand):
        def finish():
            judged.append(cand)
            return _segment(10.0 + cand.duration_s), vibration.Trace(
                np.array([0.0, 1.0]), np.zeros((2, 3)), z=0 * z_unit)
        return vibration.Built(None, finish)

    try:
        vibration.choose(model, (_segment(10.0), rigid_tr, None), build, excess, stall=stall)
        return len(judged), "met"
    except vibration.NoShaper:
        return len(judged), "none"


def test_the_shaper_search_stops_early_only_when_asked():
    n_stall, out_stall = _choose(2.0, stall=True)
    n_all, out_all = _choose(2.0, stall=False)
    assert out_stall == out_all == "none"
    # Three judged in a row without a 3 % gain: it stops after STALL_AFTER + 1 of them.
    assert n_stall == vibration.STALL_AFTER + 1
    assert n_all > 2 * n_stall                # without it every candidate the guesses allow
    # A candidate that meets the budget is still found with the early stop allowed.
    assert _choose(0.5, stall=True) == (1, "met")


@pytest.mark.parametrize("power", [2.0, 0.5, 0.25])
def test_the_stretch_search_finds_the_smallest_duration(power):
    """A peak that falls as (T0 / T)^power over the limit: the smallest duration meeting it
    is T0 * 1.3^(1/power); the search ends within STRETCH_TOL above it, never below, and in
    fewer steps than stepping by the factor alone would take (the weak powers: dozens)."""
    T0, over = 10.0, 1.3
    need = T0 * over ** (1 / power)

    def factor(T):            # Peak.factor with its duration exponent 2 (an acceleration)
        return (over * (T0 / T) ** power) ** 0.5

    search, T, steps = stages.Stretch(), T0, 0
    while True:
        steps += 1
        nxt = search.step(T, factor(T), T)
        if nxt is None:
            break
        T = nxt
    assert need * (1 - 1e-12) <= search.best <= need * (1 + stages.STRETCH_TOL)
    plain, T = 0, T0
    while factor(T) > 1.0:
        plain += 1
        T *= max(factor(T), 1.0005)
    assert steps <= max(2, plain + 1)
    if power < 1:
        assert steps < plain / 2


def _exact(tailor: bool, moved: bool = False, built: list | None = None):
    """choose() on a segment whose shaped state is exactly the shaper's factor times the rigid
    one (what convolution does to a profile ending at rest), the rigid residual falling from
    the band's low end to its top as a long move's does; returns the chosen candidate. With
    ``moved`` the shaped segments' rigid part is not the rigid segment: it has a lobe at the
    band's top that the rigid one lacks (as a change's deviation planned again for a shaper's
    lag has). ``built``: collects the candidates judged."""
    model = vibration.Model.build(0.12, 0.2, 0.004, 1e-3)
    f = model.band.f_hz
    z0 = np.zeros((f.size, 3), dtype=complex)
    z0[:, 0] = 0.05 * np.exp(-((f - 0.12) / 0.025) ** 2) * np.exp(2j * math.pi * f)
    z1 = z0.copy()
    if moved:
        z1[:, 1] = 0.01 * np.exp(-((f - 0.19) / 0.01) ** 2)
    allowed = np.full(f.size, 0.5 * model.limit)

    def excess(T, z):
        return vibration.worst_ratio(model.residual(z), allowed)

    def build(cand):
        def finish():
            if built is not None:
                built.append(cand)
            z = model.shaper(cand).factor(model.band.s)[:, None] * z1
            return _segment(10.0 + cand.duration_s), vibration.Trace(
                np.array([0.0, 1.0]), np.zeros((2, 3)), z=z)
        return vibration.Built(None, finish)

    rigid = vibration.Trace(np.array([0.0, 10.0]), np.zeros((2, 3)), z=z0)
    return vibration.choose(model, (_segment(10.0), rigid, None), build, excess,
                            tailor=tailor)[0]


def test_a_tailored_shaper_is_chosen_where_it_is_shorter():
    family, own = _exact(False), _exact(True)
    assert family.candidate.impulses is None and own.candidate.impulses is not None
    # both meet the budget; the tailored one sooner (the family attenuates the whole band)
    for got in (family, own):
        assert vibration.worst_ratio(vibration.Model.build(0.12, 0.2, 0.004, 1e-3).residual(
            got.z), np.full(241, 0.5 * 0.95e-3)) <= 1.0
    assert own.candidate.duration_s < family.candidate.duration_s - 1.0, \
        (own.candidate.duration_s, family.candidate.duration_s)


def test_a_game_that_fails_leaves_the_family(monkeypatch):
    from fastplan_cli.errors import MotionError
    from fastplan_cli.motion import game

    def out_of_pivots(G, max_pivots=None):
        raise MotionError("game: no optimum after 0 pivots", quantity="pivots", value=0)
    monkeypatch.setattr(game, "solve", out_of_pivots)
    assert _exact(True).candidate == _exact(False).candidate


def test_a_tailored_shaper_that_misses_is_tailored_again_to_what_it_shaped():
    judged = []
    own = _exact(True, moved=True, built=judged)
    family = _exact(False, moved=True)
    # the first tailored candidate, fitted to the rigid state, misses the lobe it never saw;
    # the next ones are fitted to the state its miss shows, and one of them meets the budget
    first = next(c for c in judged if c.impulses is not None)
    assert first != own.candidate and own.candidate.impulses is not None
    assert own.candidate.duration_s < family.candidate.duration_s
    model = vibration.Model.build(0.12, 0.2, 0.004, 1e-3)
    assert vibration.worst_ratio(model.residual(own.z), np.full(241, 0.5 * model.limit)) <= 1
