"""Shared strategies and checks for the motion tests."""

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from fastplan_cli.motion import Limits, State

REL = 1e-9


@st.composite
def limits(draw, angular=False):
    if angular and draw(st.booleans()):
        deg = np.pi / 180
        return Limits(draw(st.floats(0.05, 0.3)) * deg, draw(st.floats(0.01, 0.03)) * deg,
                      draw(st.floats(0.002, 0.01)) * deg)
    return Limits(draw(st.floats(0.05, 0.4)), draw(st.floats(0.01, 0.025)),
                  draw(st.floats(0.001, 0.02)))


@st.composite
def state(draw, lim: Limits, scale: float, target=False, zero_a=False):
    """An admissible state; targets also satisfy the backward condition |v - a|a|/2J| <= V
    (reachable from a held state), which the forward hold test alone does not imply."""
    p = draw(st.floats(-scale, scale))
    kind = draw(st.sampled_from(["rest", "moving", "general"]))
    if kind == "rest":
        return State(p, 0.0, 0.0)
    v = draw(st.floats(-1.0, 1.0)) * lim.v_max
    a = 0.0 if (kind == "moving" or zero_a) else draw(st.floats(-1.0, 1.0)) * lim.a_max
    b = a * abs(a) / (2 * lim.j_max)
    assume(abs(v + b) <= lim.v_max)
    if target:
        assume(abs(v - b) <= lim.v_max)
    return State(p, v, a)


@st.composite
def problems(draw, zero_a=False, angular=False):
    lim = draw(limits(angular=angular))
    scale = draw(st.sampled_from([1e-3, 1.0, 300.0]))
    s = draw(state(lim, scale, zero_a=zero_a))
    t = draw(state(lim, scale, target=True, zero_a=zero_a))
    return s, t, lim


def check_profile(prof, lim: Limits, start: State, end: State | None, duration=None):
    """Limits by phase-wise extremes and by dense sampling, boundary states, continuity."""
    x = prof.extrema()
    assert max(x.v_max, -x.v_min) <= lim.v_max * (1 + REL)
    assert max(x.a_max, -x.a_min) <= lim.a_max * (1 + REL)
    assert x.j_abs_max <= lim.j_max * (1 + REL)
    T = prof.duration
    t = np.linspace(0.0, T, 2001)
    s = prof.at(t)
    assert np.all(np.abs(s.v) <= lim.v_max * (1 + REL))
    assert np.all(np.abs(s.a) <= lim.a_max * (1 + REL))
    assert np.all(np.abs(s.j) <= lim.j_max * (1 + REL))
    b = prof.at(np.array([0.0]))
    assert abs(b.p[0] - start.p) <= 1e-12 * (1 + abs(start.p))
    assert b.v[0] == start.v and b.a[0] == start.a
    if end is not None:
        e = prof.at(np.array([T]))
        assert abs(e.p[0] - end.p) <= 1e-9
        assert abs(e.v[0] - end.v) <= 1e-9
        assert abs(e.a[0] - end.a) <= 1e-9
    if duration is not None:
        assert abs(T - duration) <= 1e-9
    # Continuity at every junction: the polynomial of phase k evaluated at its end equals the
    # stored state at the start of phase k + 1.
    dt = np.diff(prof.t)
    j = prof.j
    p_end = prof.p[:-1] + dt * (prof.v[:-1] + dt * (0.5 * prof.a[:-1] + dt * j / 6))
    assert np.allclose(p_end, prof.p[1:], rtol=0, atol=1e-9)
