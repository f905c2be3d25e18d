"""_arrays' replacements for np.unique (which imports numpy.ma on its first call) give its
results: sorted distinct values, the inverse, and the distinct rows in lexicographic order."""

import numpy as np

from fastplan_cli._arrays import unique, unique_inverse, unique_rows


def test_unique_rows_is_np_unique_axis_0():
    rng = np.random.default_rng(20)
    for _ in range(300):
        n = int(rng.integers(1, 25))
        a = np.round(rng.normal(size=(n, int(rng.integers(1, 4)))), 1)
        a[rng.integers(0, n, size=n // 2)] = a[0]          # repeated rows
        a[:, 0] = np.where(rng.random(n) < 0.3, a[0, 0], a[:, 0])   # ties in a column
        got, want = unique_rows(a), np.unique(a, axis=0)
        assert got.shape == want.shape and np.array_equal(got, want)


def test_unique_rows_of_none_and_one():
    assert unique_rows(np.zeros((0, 3))).shape == (0, 3)
    assert np.array_equal(unique_rows(np.array([[1.0, 2.0, 3.0]])), [[1.0, 2.0, 3.0]])


def test_unique_and_inverse_are_np_unique():
    rng = np.random.default_rng(21)
    for _ in range(300):
        h = np.round(rng.random(int(rng.integers(1, 40))) * 3, 1)
        u, i = unique_inverse(h)
        U, I = np.unique(h, return_inverse=True)
        assert np.array_equal(u, U) and np.array_equal(i, I) and np.array_equal(unique(h), U)
