"""The shared array helpers: golden-section search over one bracket or many at once."""

import math

import numpy as np
import pytest

from fastplan_cli._arrays import golden_section


def plain_golden(f, a, b, iterations):
    """The textbook loop on floats, one bracket, one new point a step."""
    r = (math.sqrt(5) - 1) / 2
    x1, x2 = b - r * (b - a), a + r * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        if f1 <= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - r * (b - a)
            f1 = f(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + r * (b - a)
            f2 = f(x2)
    return min((f1, x1), (f2, x2))


@pytest.mark.parametrize("seed", range(5))
def test_one_bracket_takes_the_textbook_steps(seed):
    rng = np.random.default_rng(seed)
    c, lo, hi = rng.uniform(0.2, 0.8), rng.uniform(-0.5, 0.1), rng.uniform(0.9, 1.5)
    for f in (lambda x: (x - c) ** 2, lambda x: abs(x - c) + 0.1 * math.sin(7 * x)):
        x, fx = golden_section(lambda x: f(float(x)), lo, hi, 10)
        assert (float(fx), float(x)) == plain_golden(f, lo, hi, 10)


def test_brackets_are_searched_together_one_evaluation_a_step():
    centres = np.array([0.1, 0.5, -3.0, 40.0])
    calls = []

    def f(x):
        calls.append(np.shape(x))
        return (x - centres) ** 2

    x, fx = golden_section(f, centres - 1.0, centres + 2.0, 60)
    assert calls == [(4,)] * 62
    assert np.allclose(x, centres, atol=1e-7) and np.all(fx <= 1e-14)


def test_stops_once_every_bracket_is_narrower_than_tol():
    n = []
    x, _ = golden_section(lambda x: n.append(1) or -np.cos(x), np.array([-1.0, -2.0]),
                          np.array([1.0, 1.0]), 60, tol=1e-3)
    # 3 * 0.618^k < 1e-3 first at k = 17 for the wider bracket: 2 + 17 evaluations.
    assert len(n) == 19 and np.all(np.abs(x) < 1e-3)


def test_a_maximum_by_the_negated_function_and_the_left_point_on_a_tie():
    x, fx = golden_section(lambda x: -np.sin(x), 0.0, 3.0, 60)
    assert float(x) == pytest.approx(math.pi / 2, abs=1e-7) and float(fx) == pytest.approx(-1.0)
    x, fx = golden_section(lambda x: np.zeros_like(x), 0.0, 1.0, 0)
    assert float(x) == pytest.approx(1 - (math.sqrt(5) - 1) / 2) and float(fx) == 0.0


@pytest.mark.parametrize("n", [1, 2, 5, 17, 45])
def test_chebyshev_nodes_are_the_zeros_of_t_n(n):
    from numpy.polynomial import chebyshev as C
    from fastplan_cli._arrays import chebyshev_nodes
    x = chebyshev_nodes(n)
    assert x.shape == (n,) and np.all(np.diff(x) < 0) and np.all(np.abs(x) < 1)
    assert np.max(np.abs(C.chebval(x, [0] * n + [1]))) < 1e-13 * n
    assert np.allclose(x, -x[::-1], atol=1e-15)      # symmetric about 0
