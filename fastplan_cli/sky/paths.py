"""Smooth feed paths with exact derivatives: piecewise Chebyshev fits of a smooth function of
time, evaluated with their first three derivatives.

The observed direction of a source is smooth (C-infinity) in time but each evaluation costs a
rotation chain; fitting it once per observation on Chebyshev nodes, a few minutes a piece,
gives its value, velocity, acceleration and jerk at every sample from a polynomial, accurate to
about 1e-15 of the value and 1e-15 per s^k in its derivatives (tests/sky/test_paths.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.polynomial import chebyshev as C

from .._arrays import chebyshev_nodes, unique
from ..units import NS


@dataclass(frozen=True)
class ChebyshevPath:
    """Piecewise Chebyshev series of a vector function of time.

    ``t0_ns``: origin; ``edges_s``: piece boundaries in s from ``t0_ns`` (P+1,);
    ``coeffs``: (P, 4, D, deg+1) series of the function and its first three derivatives per
    component, in the piece's scaled variable.
    """

    t0_ns: int
    edges_s: np.ndarray
    coeffs: np.ndarray

    @classmethod
    def fit(cls, f: Callable[[np.ndarray], np.ndarray], start_ns: int, end_ns: int,
            piece_s: float = 600.0, degree: int = 16) -> "ChebyshevPath":
        """Fit ``f`` (int64 ns array -> (D, N) array) on [start_ns, end_ns]."""
        span_s = max((end_ns - start_ns) / NS, 1e-3)
        pieces = max(1, int(np.ceil(span_s / piece_s)))
        edges = np.linspace(0.0, span_s, pieces + 1)
        x = chebyshev_nodes(degree + 1)
        mids, halves = 0.5 * (edges[:-1] + edges[1:]), 0.5 * np.diff(edges)
        t_s = (mids[:, None] + halves[:, None] * x[None, :]).ravel()
        t_ns = start_ns + np.round(t_s * NS).astype(np.int64)
        # Fit on the exact instants used (the rounding to ns moves the nodes slightly).
        x_exact = (((t_ns - start_ns) / NS).reshape(pieces, -1) - mids[:, None]) / halves[:, None]
        vals = np.asarray(f(t_ns))
        dims = vals.shape[0]
        vals = vals.reshape(dims, pieces, degree + 1)
        coeffs = np.zeros((pieces, 4, dims, degree + 1))
        for p in range(pieces):
            V = C.chebvander(x_exact[p], degree)
            c, *_ = np.linalg.lstsq(V, vals[:, p, :].T, rcond=None)   # (deg+1, D)
            c = c.T
            coeffs[p, 0] = c
            for order in (1, 2, 3):
                d = C.chebder(c, m=order, axis=1) / halves[p] ** order
                coeffs[p, order, :, : d.shape[1]] = d
        return cls(int(start_ns), edges, coeffs)

    @property
    def end_ns(self) -> int:
        return self.t0_ns + int(round(self.edges_s[-1] * NS))

    def evaluate(self, t_ns: np.ndarray) -> np.ndarray:
        """(4, N, D): value and first three time derivatives (per s) at ``t_ns``."""
        return self.evaluate_s((np.asarray(t_ns, dtype=np.int64) - self.t0_ns) / NS)

    def evaluate_s(self, t_s: np.ndarray) -> np.ndarray:
        """As :meth:`evaluate`, at float seconds from ``t0_ns`` (within the fitted span)."""
        t_s = np.atleast_1d(np.asarray(t_s, dtype=float))
        if t_s.size and (t_s.min() < -1e-6 or t_s.max() > self.edges_s[-1] + 1e-6):
            raise ValueError(f"ChebyshevPath: {t_s.min():.3f}..{t_s.max():.3f} s lies outside "
                             f"the fitted span 0..{self.edges_s[-1]:.3f} s")
        piece = np.clip(np.searchsorted(self.edges_s, t_s, side="right") - 1, 0,
                        len(self.edges_s) - 2)
        out = np.empty((4, t_s.size, self.coeffs.shape[2]))
        for p in unique(piece):
            sel = piece == p
            mid = 0.5 * (self.edges_s[p] + self.edges_s[p + 1])
            half = 0.5 * (self.edges_s[p + 1] - self.edges_s[p])
            x = (t_s[sel] - mid) / half
            for order in range(4):
                out[order, sel] = C.chebval(x, self.coeffs[p, order].T).T
        return out
