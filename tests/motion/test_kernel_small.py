"""The motion kernel's Python-float paths (integrate, the push family, the root finder) give
numpy's numbers exactly."""

import numpy as np
import pytest

from fastplan_cli.motion import _kernel as K


@pytest.mark.parametrize("n", [1, 2, 7, 16])
def test_small_integrate_is_bit_identical_to_numpy(n, monkeypatch):
    rng = np.random.default_rng(n)
    for _ in range(200):
        d = np.abs(rng.normal(size=(n, 5))) * rng.choice([0.0, 1.0, 10.0], size=(n, 5))
        j = rng.choice([-1.0, 0.0, 1.0], size=(n, 5)) * 0.003
        p0, v0, a0 = rng.normal(), rng.normal(size=n) * 0.1, rng.normal(size=n) * 0.01
        small = K.integrate(p0, v0, a0, d, j)
        with monkeypatch.context() as m:
            m.setattr(K, "SMALL", -1)
            ref = K.integrate(p0, v0, a0, d, j)
        for x, y in zip(small, ref):
            assert x.shape == y.shape and np.array_equal(x, y)


@pytest.mark.parametrize("n", [1, 3, 8, 16])
def test_small_family_is_bit_identical_to_numpy(n, monkeypatch):
    from fastplan_cli.motion import _extremal as E
    rng = np.random.default_rng(100 + n)
    for _ in range(300):
        V, A, J = 10 ** rng.uniform(-2, 0), 10 ** rng.uniform(-3, -1), 10 ** rng.uniform(-4, -1)
        c = E.Problem(rng.uniform(-V, V), rng.uniform(-A, A), rng.uniform(-V, V),
                      rng.uniform(-A, A), V, A, J)
        theta = np.abs(rng.normal(size=n)) * rng.choice([0.0, 1.0, 30.0], size=n)
        sg = rng.choice([-1.0, 1.0], size=n) if rng.random() < 0.5 else rng.choice([-1.0, 1.0])
        br = rng.choice([-1.0, 1.0], size=n) if rng.random() < 0.5 else rng.choice([-1.0, 1.0])
        small = E.family(c, theta, sg, br)
        with monkeypatch.context() as m:
            m.setattr(E, "SMALL", -1)
            ref = E.family(c, theta, sg, br)
        for x, y in zip(small, ref):
            assert x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x, y)


def _piecewise(x):
    """A function whose shape changes inside the bracket (like the families' T and P)."""
    return np.where(x < 0.3, 2.0 * x - 0.5, np.sqrt(np.abs(x)) - 0.6) + 1e-3 * x ** 3


@pytest.mark.parametrize("ftol", [0.0, 1e-12, 1e-3])
def test_bisect_row_is_bit_identical_to_bisect(ftol):
    rng = np.random.default_rng(7)
    lo = rng.uniform(-1.0, 0.25, size=64)
    hi = rng.uniform(0.9, 3.0, size=64)
    ref = K.bisect(_piecewise, lo, hi, ftol=ftol)
    rows = [K.bisect_row(lambda x: float(_piecewise(np.float64(x))), a, b, ftol=ftol)
            for a, b in zip(lo.tolist(), hi.tolist())]
    assert np.array_equal(np.array(rows), ref)
    assert np.all(np.abs(_piecewise(ref)) <= max(ftol, 1e-12))


def test_bisect_row_stops_at_an_end_within_tolerance():
    assert K.bisect_row(lambda x: x - 1.0, 1.0, 5.0, ftol=1e-9) == 1.0
    assert K.bisect(lambda x: x - 1.0, [1.0], [5.0], ftol=1e-9)[0] == 1.0


def test_curves_grid_values_are_the_family_at_the_grid():
    """The domain-edge points are inserted with the family's values found while bisecting;
    they are the values the family has there."""
    from fastplan_cli.motion import _extremal as E, _reach as R
    rng = np.random.default_rng(11)
    inserted = 0
    for _ in range(60):
        V, A, J = 10 ** rng.uniform(-2, 0), 10 ** rng.uniform(-3, -1), 10 ** rng.uniform(-4, -1)
        c = E.Problem(rng.uniform(-V, V) * 0.9, rng.uniform(-A, A) * 0.5,
                      rng.uniform(-V, V) * 0.9, rng.uniform(-A, A) * 0.5, V, A, J)
        cv = R.curves(c)
        T, P, valid, _, _ = E.family(c, cv.theta, cv.sg, cv.br)
        assert np.array_equal(T, cv.T, equal_nan=True) and np.array_equal(P, cv.P, equal_nan=True)
        assert np.array_equal(valid, cv.valid)
        inserted += int(np.sum(np.diff(cv.valid.astype(int)) != 0))
    assert inserted > 0


def test_family_row_valid_is_family_rows_validity():
    from fastplan_cli.motion import _extremal as E
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(3000):
        V, A, J = 10 ** rng.uniform(-2, 0), 10 ** rng.uniform(-3, -1), 10 ** rng.uniform(-4, -1)
        c = E.Problem(rng.uniform(-V, V), rng.uniform(-A, A), rng.uniform(-V, V),
                      rng.uniform(-A, A), V, A, J)
        th = float(abs(rng.normal()) * rng.choice([0.0, 1.0, 30.0]))
        sg, br = float(rng.choice([-1.0, 1.0])), float(rng.choice([-1.0, 1.0]))
        valid = E.family_row(c, th, sg, br)[2]
        assert E.family_row_valid(c, th, sg, br) == valid
        seen.add(valid)
    assert seen == {True, False}
