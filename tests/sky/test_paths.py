"""sky/paths.py: a piecewise Chebyshev fit of a smooth function of time reproduces it and its
first three derivatives (against the function's own closed-form derivatives), across piece
boundaries, and refuses instants outside its span."""

from __future__ import annotations

import numpy as np
import pytest

from fastplan_cli.sky.paths import ChebyshevPath
from fastplan_cli.units import NS

W = 7.2921150e-5          # rad/s: a source's direction turns at about the Earth's rate
T0 = 1_797_120_000 * NS   # 2026-12-13T00:00:00Z


def _direction(t_s, order):
    """A unit vector turning like a source's direction, and its derivatives in closed form."""
    ph, ps = W * t_s + 0.3, 0.5 * W * t_s
    c, s = np.cos, np.sin
    # d^k/dt^k cos(a t + b) = a^k cos(a t + b + k pi/2)
    k = order * np.pi / 2
    return np.stack([0.8 * W ** order * c(ph + k), 0.8 * W ** order * s(ph + k),
                     0.6 * (0.5 * W) ** order * c(ps + k)])


def _f(t_ns):
    return _direction((t_ns - T0) / NS, 0)


@pytest.mark.parametrize("span_s", [240.0, 3600.0])
def test_values_and_derivatives_match_the_function(span_s):
    path = ChebyshevPath.fit(_f, T0, T0 + round(span_s * NS))
    t_s = np.linspace(0.0, span_s, 4001)
    got = path.evaluate(T0 + np.round(t_s * NS).astype(np.int64))
    for order in range(4):
        err = np.max(np.abs(got[order] - _direction(t_s, order).T))
        # the value to about 1e-15 (module docstring), its derivatives to 1e-15 per s^k: on
        # the focal surface (162 m) 2e-13 m and 2e-13 m/s^k, far below anything the plan
        # resolves (measured: 1.3e-15, then 3e-16, 1e-16, 3e-17)
        assert err < (5e-15 if order == 0 else 1e-15), (order, err)


def test_pieces_join_smoothly_at_their_edges():
    path = ChebyshevPath.fit(_f, T0, T0 + 1800 * NS, piece_s=600.0)
    assert path.edges_s.size == 4
    for edge in path.edges_s[1:-1]:
        t_s = np.array([edge - 1e-9, edge + 1e-9])     # the last of one piece, the next's first
        got = path.evaluate_s(t_s)
        for order in range(4):
            err = np.max(np.abs(got[order] - _direction(t_s, order).T))
            assert err < (5e-15 if order == 0 else 1e-15), (order, err)


def test_instants_outside_the_span_are_refused():
    path = ChebyshevPath.fit(_f, T0, T0 + 60 * NS)
    with pytest.raises(ValueError, match="outside the fitted span"):
        path.evaluate(np.array([T0 + 61 * NS]))
