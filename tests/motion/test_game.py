"""The matrix-game solver behind tailored shapers (motion/game.py) against scipy's HiGHS linear
programme (an independent solver), against games with known values, and against the shaping
problem it serves (motion/shaping.tailored)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from fastplan_cli.errors import MotionError
from fastplan_cli.motion import game
from fastplan_cli.motion import shaping as sh

from .conftest import MOTION_SLOW


def highs_value(G):
    """min over the simplex of max_j (G a)_j by HiGHS: min r s.t. G a <= r, sum a = 1."""
    m, n = G.shape
    r = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.hstack([G, -np.ones((m, 1))]),
                b_ub=np.zeros(m), A_eq=np.r_[np.ones(n), 0.0][None, :], b_eq=[1.0],
                bounds=[(0, None)] * n + [(None, None)], method="highs")
    assert r.status == 0
    return r.x[-1]


@settings(MOTION_SLOW)
@given(m=st.integers(1, 40), n=st.integers(1, 30), seed=st.integers(0, 2 ** 32 - 1),
       ints=st.booleans())
def test_value_and_strategy_match_highs(m, n, seed, ints):
    rng = np.random.default_rng(seed)
    # small integers make ties and degenerate pivots common
    G = rng.integers(-3, 4, size=(m, n)).astype(float) if ints else rng.normal(size=(m, n))
    v, a = game.solve(G)
    assert np.all(a >= 0.0) and abs(a.sum() - 1.0) < 1e-12
    # the strategy reaches the value it reports, and that is the optimum
    assert abs((G @ a).max() - v) <= 1e-9 * (1 + abs(v))
    assert abs(v - highs_value(G)) <= 1e-8 * (1 + abs(v))


def test_known_games():
    # matching pennies: value 0, each side half
    v, a = game.solve(np.array([[1.0, -1.0], [-1.0, 1.0]]))
    assert abs(v) < 1e-15 and np.allclose(a, [0.5, 0.5], atol=1e-15)
    # a dominated column is never played
    v, a = game.solve(np.array([[1.0, 5.0], [2.0, 6.0]]))
    assert v == pytest.approx(2.0) and a[1] == 0.0
    # one row: the smallest entry
    v, a = game.solve(np.array([[3.0, -2.0, 7.0]]))
    assert v == pytest.approx(-2.0) and a[1] == pytest.approx(1.0)


def test_empty_and_pivot_limit_are_errors():
    with pytest.raises(MotionError):
        game.solve(np.zeros((0, 3)))
    G = np.random.default_rng(3).normal(size=(30, 20))
    with pytest.raises(MotionError, match="pivots"):
        game.solve(G, max_pivots=2)


def test_the_same_strategy_every_time():
    G = np.random.default_rng(7).normal(size=(248, 91))
    v1, a1 = game.solve(G)
    v2, a2 = game.solve(G.copy())
    assert v1 == v2 and np.array_equal(a1, a2)


BAND = sh.Band.grid(0.12, 0.2, 0.004, 241)
# A long move's residual over the band: most of it at the low end (an on/off change's rigid
# profile leaves 54 mm at 0.12 Hz and 0.03 mm at 0.2 Hz; this falls alike).
WEIGHT = np.exp(-((BAND.f_hz - 0.12) / 0.025) ** 2) + 1e-3


@pytest.mark.parametrize("D", [4.0, 7.3, 9.0])
def test_tailored_shaper_is_the_linear_programme_optimum(D):
    """The tailored shaper of duration D against HiGHS on the same grid and frequencies with
    64 half-planes per frequency (close to the true |factor|): it is no better than that
    optimum, and worse by at most the 8 half-planes' inscribed bound."""
    s, w = BAND.s[::8], WEIGHT[::8]
    S, worst = sh.tailored(s, w, D)
    assert S.t[0] == 0.0 and S.duration <= D + 1e-12 and np.all(np.diff(S.t) > 0)
    assert np.all(S.amp > 0.0) and abs(S.amp.sum() - 1.0) < 1e-12
    grid = np.linspace(0.0, D, math.ceil(D / sh.TAILOR_STEP_S - 1e-9) + 1)
    k = S.t / (grid[1] - grid[0])             # impulses on the grid
    assert np.all(np.abs(k - np.round(k)) < 1e-9)
    E = w[:, None] * np.exp(s[:, None] * (D - grid[None, :]))
    th = np.arange(64) * 2 * math.pi / 64
    ref = highs_value((np.exp(-1j * th)[:, None, None] * E[None]).real.reshape(-1, grid.size))
    assert ref * (1 - 1e-9) <= worst <= ref / math.cos(math.pi / sh.TAILOR_DIRECTIONS)
    assert worst == pytest.approx(float(np.max(w * np.abs(S.factor(s)))))


def test_tailored_beats_the_family_where_the_residual_is_uneven():
    """Weighted by a residual concentrated at the band's low end, a tailored shaper as long as
    the family's 3-stage one leaves a fraction of that one's weighted residual over the whole
    band (it was designed on 31 of the 241 frequencies)."""
    fam = sh.spread(3, 0.12, 0.2, 0.004)
    S, _ = sh.tailored(BAND.s[::8], WEIGHT[::8], fam.duration)
    fam_worst = np.max(WEIGHT * np.abs(fam.factor(BAND.s)))
    got = np.max(WEIGHT * np.abs(S.factor(BAND.s)))
    assert got < 0.5 * fam_worst
