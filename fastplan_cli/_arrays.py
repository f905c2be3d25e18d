"""Small array helpers shared across modules."""

from __future__ import annotations

import math

import numpy as np

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
"""The golden section's ratio, 0.618..."""


def unique(a) -> np.ndarray:
    """``np.unique(a)`` for arrays without NaN: the sorted distinct values, flattened.

    numpy 2's ``np.unique`` imports ``numpy.ma`` on its first call, 7-20 ms of every start;
    this is the same result (sort, then drop repeats) without it."""
    s = np.sort(np.ravel(a))
    if s.size > 1:
        s = s[np.concatenate(([True], s[1:] != s[:-1]))]
    return s


def unique_inverse(a) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(a, return_inverse=True)`` for 1-D arrays without NaN."""
    u = unique(a)
    return u, np.searchsorted(u, np.ravel(a))


def unique_rows(a) -> np.ndarray:
    """``np.unique(a, axis=0)`` for 2-D arrays without NaN: the distinct rows, in
    lexicographic order."""
    a = np.asarray(a)
    s = a[np.lexsort(a.T[::-1])]
    if s.shape[0] > 1:
        s = s[np.concatenate(([True], np.any(s[1:] != s[:-1], axis=1)))]
    return s


def golden_section(f, a, b, iterations: int, tol: float = 0.0):
    """Golden-section search for the least value of ``f`` on each bracket ``[a, b]`` (floats,
    or arrays of brackets searched together; ``f`` unimodal on each): ``iterations`` steps of
    one evaluation of ``f`` (an array of points, one per bracket) each, fewer once every
    bracket is narrower than ``tol``. Returns ``(x, f(x))`` at the better of the last two
    interior points (the left one on a tie), as arrays of the brackets' shape."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    x1, x2 = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    f1, f2 = np.asarray(f(x1), dtype=float), np.asarray(f(x2), dtype=float)
    for _ in range(iterations):
        if np.all(b - a < tol):
            break
        left = f1 <= f2                  # the least lies in [a, x2]: x1 becomes its x2
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        x = np.where(left, b - GOLDEN * (b - a), a + GOLDEN * (b - a))
        fx = np.asarray(f(x), dtype=float)
        x1, x2 = np.where(left, x, x2), np.where(left, x1, x)
        f1, f2 = np.where(left, fx, f2), np.where(left, f1, fx)
    first = f1 <= f2
    return np.where(first, x1, x2), np.where(first, f1, f2)


def chebyshev_nodes(n: int) -> np.ndarray:
    """The ``n`` first-kind Chebyshev nodes ``cos(pi (k + 1/2) / n)`` on [-1, 1], k = 0 .. n-1
    (from +1 down)."""
    return np.cos(np.pi * (np.arange(n) + 0.5) / n)
