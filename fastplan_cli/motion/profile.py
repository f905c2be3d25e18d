"""Profile data: boundary states, limits, and one axis's piecewise-constant-jerk profile.

A :class:`Profile` is the data half of Ruckig's ``Profile``/``Trajectory`` split: phase
boundaries, the jerk of each phase and the state at each boundary. Evaluation at an array of
times is vectorised (``np.searchsorted`` over the boundaries, one cubic per phase).

Units are SI (m, m/s, m/s^2, m/s^3) or the angular equivalents (rad, rad/s, ...); times are
float seconds from the start of the profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fastplan_cli.errors import MotionError

# Relative slack allowed on the limits when checking a boundary state; the solvers themselves
# keep profiles within 1e-9 relative of every limit.
_ADMIT_EPS = 1e-12


@dataclass(frozen=True)
class State:
    """Kinematic state of one axis: position p, velocity v (per s), acceleration a (per s^2)."""

    p: float = 0.0
    v: float = 0.0
    a: float = 0.0


@dataclass(frozen=True)
class Limits:
    """Symmetric limits |v| <= v_max, |a| <= a_max, |j| <= j_max (SI or angular units)."""

    v_max: float
    a_max: float
    j_max: float

    @classmethod
    def of(cls, axis) -> "Limits":
        """The engine's limits of a config's ``speed``, ``acceleration`` and ``jerk`` (an
        ``input.config.AxisLimits``, or any value with those three fields)."""
        return cls(axis.speed, axis.acceleration, axis.jerk)


@dataclass(frozen=True)
class Samples:
    """Position, velocity, acceleration and jerk at an array of times (same shape as ``t``)."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray


@dataclass(frozen=True)
class Extrema:
    """Exact extreme values over a profile, found phase by phase (not by sampling)."""

    v_min: float
    v_max: float
    a_min: float
    a_max: float
    j_abs_max: float


@dataclass(frozen=True)
class Profile:
    """One axis: ``n`` phases of constant jerk.

    ``t`` holds the n + 1 phase boundaries (``t[0] == 0``, ``t[-1]`` is the duration), ``j`` the
    jerk of each phase, and ``p``, ``v``, ``a`` the state at each boundary (n + 1 values each).
    A zero-duration profile has one phase of zero length.
    """

    t: np.ndarray
    j: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @property
    def duration(self) -> float:
        """Total duration in s."""
        return float(self.t[-1])

    @property
    def start(self) -> State:
        return State(float(self.p[0]), float(self.v[0]), float(self.a[0]))

    @property
    def end(self) -> State:
        return State(float(self.p[-1]), float(self.v[-1]), float(self.a[-1]))

    @staticmethod
    def from_phases(start: State, durations, jerks, *, duration: float | None = None) -> "Profile":
        """Integrate ``start`` through phases of the given durations (s) and jerks.

        Phases shorter than 1e-15 s are dropped. With ``duration`` the last boundary is set to
        exactly that value (absorbing rounding of order 1e-13 s in the phase sums), so prescribed
        durations are met to the last bit.
        """
        d = np.asarray(durations, dtype=float).ravel()
        jj = np.asarray(jerks, dtype=float).ravel()
        keep = d > 1e-15
        d, jj = d[keep], jj[keep]
        if d.size == 0:
            d, jj = np.zeros(1), np.zeros(1)
        n = d.size
        t = np.zeros(n + 1)
        p = np.zeros(n + 1)
        v = np.zeros(n + 1)
        a = np.zeros(n + 1)
        p[0], v[0], a[0] = start.p, start.v, start.a
        for k in range(n):
            dt, jk = d[k], jj[k]
            t[k + 1] = t[k] + dt
            p[k + 1] = p[k] + dt * (v[k] + dt * (0.5 * a[k] + dt * jk / 6.0))
            v[k + 1] = v[k] + dt * (a[k] + 0.5 * dt * jk)
            a[k + 1] = a[k] + dt * jk
        if duration is not None and n > 0 and t[-1] > 0:
            t[-1] = duration
        for arr in (t, jj, p, v, a):
            arr.setflags(write=False)
        return Profile(t=t, j=jj, p=p, v=v, a=a)

    def at(self, t) -> Samples:
        """Evaluate at an array of times ``t`` (s); returns :class:`Samples` of the same shape.

        Outside [0, T] the first (t < 0) or last (t > T) constant-jerk polynomial is continued,
        not the held boundary state, so derivatives at the boundaries are exact one-sided values
        and a caller probing slightly outside sees a smooth continuation.
        """
        tt = np.asarray(t, dtype=float)
        n = self.j.size
        idx = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, n - 1)
        dt = tt - self.t[idx]
        jk = self.j[idx]
        ak = self.a[idx]
        vk = self.v[idx]
        pk = self.p[idx]
        return Samples(
            t=tt,
            p=pk + dt * (vk + dt * (0.5 * ak + dt * jk / 6.0)),
            v=vk + dt * (ak + 0.5 * dt * jk),
            a=ak + dt * jk,
            j=jk + 0.0 * dt,
        )

    def extrema(self) -> Extrema:
        """Phase-wise extreme velocity, acceleration and |jerk| over [0, T].

        Acceleration is linear within a phase, so its extremes are at boundaries; velocity is
        quadratic, so its extremes are at boundaries or where the acceleration crosses zero.
        """
        dur = np.diff(self.t)
        a0 = self.a[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            tz = np.where(self.j != 0, -a0 / self.j, -1.0)
            vz = self.v[:-1] - np.where(self.j != 0, a0 * a0 / (2 * self.j), 0.0)
        inside = (tz > 0) & (tz < dur)
        vs = np.concatenate([self.v, vz[inside]])
        return Extrema(v_min=float(vs.min()), v_max=float(vs.max()), a_min=float(self.a.min()),
                       a_max=float(self.a.max()), j_abs_max=float(np.abs(self.j).max()))


def check_limits(limits: Limits, axis: str) -> None:
    """Raise :class:`MotionError` unless every limit is finite and strictly positive."""
    for name, value in (("v_max", limits.v_max), ("a_max", limits.a_max), ("j_max", limits.j_max)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
            raise MotionError(
                f"{axis}: limit {name} = {value!r} must be a finite positive number",
                axis=axis, quantity=name, value=_as_float(value), limit=None)


def check_state(state: State, limits: Limits, axis: str, which: str) -> None:
    """Raise :class:`MotionError` unless ``state`` is finite and can be held within ``limits``.

    Holdable means |a| <= A and |v + a|a|/(2J)| <= V: bringing the acceleration to zero as fast
    as the jerk limit allows must not carry the velocity past its limit.
    """
    for name in ("p", "v", "a"):
        value = getattr(state, name)
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)):
            raise MotionError(f"{axis}: {which} {name} = {value!r} is not a finite number",
                              axis=axis, quantity=f"{which}.{name}", value=_as_float(value))
    V, A, J = limits.v_max, limits.a_max, limits.j_max
    if abs(state.a) > A * (1 + _ADMIT_EPS):
        raise MotionError(
            f"{axis}: {which} acceleration {state.a:.6g} exceeds the limit {A:.6g}; "
            f"give a boundary acceleration within +-{A:.6g}",
            axis=axis, quantity=f"{which}.a", value=state.a, limit=A)
    braked = state.v + state.a * abs(state.a) / (2 * J)
    if abs(braked) > V * (1 + _ADMIT_EPS):
        raise MotionError(
            f"{axis}: {which} state (v={state.v:.6g}, a={state.a:.6g}) cannot be held: braking the "
            f"acceleration at the jerk limit {J:.6g} carries the velocity to {braked:.6g}, beyond the "
            f"limit {V:.6g}; reduce the boundary velocity or acceleration",
            axis=axis, quantity=f"{which}.v", value=braked, limit=V)


def _as_float(value) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
