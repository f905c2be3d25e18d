"""_reach.curves keeps the sampled reachable set of the problems it was asked for: the kept
curves are the ones a fresh sampling gives, bit for bit, read-only, and keyed by the exact
values (0.0 and -0.0 apart)."""

import numpy as np
import pytest

from fastplan_cli.motion import _reach as R
from fastplan_cli.motion._extremal import Problem


def _arrays(cv):
    arcs = [getattr(a, f) for a in cv.arcs for f in ("d1", "j1", "d2", "j2")]
    return [cv.theta, cv.sg, cv.br, cv.T, cv.P, cv.valid, cv.seg_ok, cv.star.d, cv.star.j,
            *arcs]


@pytest.mark.parametrize("c", [Problem(0.0, 0.0, 0.0, 0.0, 0.4, 0.025, 0.005),
                               Problem(0.01, -0.002, 0.03, 0.001, 0.05, 0.01, 0.01)])
def test_kept_curves_are_a_fresh_sampling(c):
    kept = R.curves(c)
    assert R.curves(c) is kept
    fresh = R.sample(c)
    assert kept.c == fresh.c and kept.t_star == fresh.t_star and kept.star.P == fresh.star.P
    for x, y in zip(_arrays(kept), _arrays(fresh)):
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
    for x in _arrays(kept):
        with pytest.raises(ValueError):
            x[...] = 0


def test_signed_zeros_are_different_problems():
    a = R.curves(Problem(0.0, 0.0, 0.0, 0.0, 0.3, 0.02, 0.004))
    b = R.curves(Problem(-0.0, 0.0, 0.0, 0.0, 0.3, 0.02, 0.004))
    assert a is not b
    assert np.copysign(1.0, b.c.v0) == -1.0 and np.copysign(1.0, a.c.v0) == 1.0
