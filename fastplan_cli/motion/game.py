"""The value and a minimising strategy of a matrix game: ``min over a in the simplex of
max_j (G a)_j``, by the simplex method on a dense condensed (Tucker) tableau.

Used to design the shortest positive shaper for a segment (motion/shaping.py, :func:`tailored`):
its impulses on a time grid are the strategy, each row of ``G`` one direction of one
frequency's weighted residual.

The game is the linear programme ``max sum u  s.t.  G' u <= 1, u >= 0`` with ``G' = G + c``
shifted positive (then ``a = u / sum u`` and the value is ``1 / sum u - c``); the origin is
feasible, so no first phase is needed. Pivots use Dantzig's rule (the most negative reduced
cost, the lowest index on ties) and Bland's rule once an objective has not improved for a
while, so the method cannot cycle. Every update is an element-wise numpy operation (no BLAS,
whose summation order depends on the thread count): the result is the same on every machine
for the same numpy.
"""

from __future__ import annotations

import numpy as np

from fastplan_cli.errors import MotionError

PIVOT_TOL = 1e-11          # a pivot smaller than this (the tableau is scaled to entries >= 1)
COST_TOL = 1e-12           # reduced costs above -COST_TOL are optimal
STALL_PIVOTS = 50          # pivots without progress before Bland's rule takes over


def solve(G: np.ndarray, max_pivots: int | None = None) -> tuple[float, np.ndarray]:
    """The game's value and a minimising strategy ``a`` (non-negative, summing to 1) for the
    real matrix ``G`` (m, n). Raises MotionError if the pivots run out (not seen: the limit
    is 20 (m + n))."""
    G = np.asarray(G, dtype=float)
    m, n = G.shape
    if m == 0 or n == 0:
        raise MotionError("game: an empty matrix has no value", quantity="shape", value=m * n)
    c = 1.0 - float(G.min())
    T = np.empty((m + 1, n + 1))
    T[:m, :n] = G + c
    T[:m, n] = 1.0
    T[m, :n] = -1.0
    T[m, n] = 0.0
    col_var = np.arange(n)                 # nonbasic: u_0..u_{n-1} first
    row_var = n + np.arange(m)             # basic: the slacks
    limit = max_pivots if max_pivots is not None else 20 * (m + n)
    best, since = -np.inf, 0
    for _ in range(limit):
        cost = T[m, :n]
        if since < STALL_PIVOTS:
            q = int(np.argmin(cost))
            if cost[q] >= -COST_TOL:
                break
        else:                              # Bland: the lowest-labelled improving variable
            improving = np.nonzero(cost < -COST_TOL)[0]
            if improving.size == 0:
                break
            q = int(improving[np.argmin(col_var[improving])])
        colq = T[:m, q]
        ok = colq > PIVOT_TOL
        if not np.any(ok):
            raise MotionError("game: the programme is unbounded (cannot be: G' > 0)",
                              quantity="pivot", value=float(colq.max()))
        ratio = np.where(ok, T[:m, n] / np.where(ok, colq, 1.0), np.inf)
        rmin = ratio.min()
        ties = np.nonzero(ratio <= rmin)[0]
        p = int(ties[np.argmin(row_var[ties])]) if ties.size > 1 else int(ties[0])
        _pivot(T, p, q)
        row_var[p], col_var[q] = col_var[q], row_var[p]
        value = T[m, n]
        if value > best * (1 + 1e-15) + 1e-300:
            best, since = value, 0
        else:
            since += 1
    else:
        raise MotionError(f"game: no optimum after {limit} pivots", quantity="pivots",
                          value=limit)
    u = np.zeros(n)
    basic = row_var < n
    u[row_var[basic]] = np.maximum(T[:m, n][basic], 0.0)
    total = float(u.sum())
    return 1.0 / total - c, u / total


def _pivot(T: np.ndarray, p: int, q: int) -> None:
    """Exchange row ``p``'s basic variable with column ``q``'s (in place)."""
    piv = T[p, q]
    row = T[p] / piv
    col = T[:, q].copy()
    T -= col[:, None] * row[None, :]
    T[p] = row
    T[:, q] = -col / piv
    T[p, q] = 1.0 / piv
