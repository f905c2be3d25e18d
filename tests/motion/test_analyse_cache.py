"""analyse keeps its recent results by the bits of the problem, read-only."""

import numpy as np
import pytest

from fastplan_cli.motion import _axis
from fastplan_cli.motion._extremal import Problem


def _problem(v0=0.0):
    return Problem(v0, 0.002, 0.05, 0.0, 0.2, 0.01, 0.004)


def test_the_same_problem_gets_the_same_result():
    a = _axis.analyse(_problem(), 1.5, "x")
    b = _axis.analyse(_problem(), 1.5, "x")
    assert b[0] is a[0] and b[2] is a[2]
    # Another displacement is another analysis (its reachable set, a function of the problem
    # alone, may be shared: motion/_reach.py keeps those too).
    other = _axis.analyse(_problem(), 1.5 + 1e-12, "x")
    assert other is not a and other[1] is not a[1]


def test_zeros_of_either_sign_are_distinct_problems():
    a = _axis.analyse(_problem(0.0), 1.5, "x")
    b = _axis.analyse(_problem(-0.0), 1.5, "x")
    assert b[2] is not a[2]
    assert a[0] == b[0]


def test_kept_results_are_read_only():
    block, edges, cv = _axis.analyse(_problem(), 2.5, "x")
    with pytest.raises(ValueError):
        cv.T[0] = 1.0
    with pytest.raises(ValueError):
        cv.star.d[0] = 1.0
    with pytest.raises(TypeError):
        edges[0.0] = None
    assert edges
    for e in edges.values():
        with pytest.raises(ValueError):
            e.j[0] = 0.0
    assert np.isfinite(block.t_min)
