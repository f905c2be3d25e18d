"""Small array helpers shared across modules."""

from __future__ import annotations

import numpy as np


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
