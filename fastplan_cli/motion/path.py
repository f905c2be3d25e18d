"""Path form: one scalar profile s(t) along a geometric path whose point must respect vector limits.

For a curve with curvature k (1/m), curvature rate k' = dk/ds (1/m^2) and torsion w (1/m), the
point's acceleration is s'' T + k s'^2 N and its jerk
(s''' - k^2 s'^3) T + (3 k s' s'' + k' s'^3) N + k w s'^3 B (Frenet-Serret; planar constant
curvature has only the first two terms). With scalar limits |s'| <= Vs, |s''| <= As,
|s'''| <= Js the magnitudes are bounded by

    |a| <= sqrt(As^2 + (k Vs^2)^2)
    |j| <= sqrt((Js + k^2 Vs^3)^2 + (3 k Vs As + |k'| Vs^3)^2 + (k w Vs^3)^2)

so choosing As = sqrt(A^2 - (k Vs^2)^2) and Js from the second line keeps the vector limits
for every profile within the scalar ones. Vs trades cruise speed against As and Js; it is chosen
to minimise the duration (at 400 mm/s on the 162.15 m focal sphere k Vs^2 = 0.99 mm/s^2, so the
tangential budget drops just below 25 mm/s^2).

``shape`` names the profile shape of s(t): "optimal" (time-optimal, :mod:`.minimum` and
:mod:`.fixed`) or "paper" (the paper's triangular pulses, :mod:`.paper`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from fastplan_cli.errors import MotionError
from fastplan_cli.motion.fixed import fixed_duration
from fastplan_cli.motion.minimum import AxisPlan, Block, min_time, reachable_durations
from fastplan_cli.motion.paper import paper_fixed_duration, paper_min_time, paper_rest_to_rest_time
from fastplan_cli.motion.profile import Limits, Profile, State, check_limits


@dataclass(frozen=True)
class PathGeometry:
    """Length (m) and bounds on |curvature| (1/m), |d curvature / ds| (1/m^2), |torsion| (1/m)."""

    length_m: float
    curvature_per_m: float = 0.0
    curvature_rate_per_m2: float = 0.0
    torsion_per_m: float = 0.0


@dataclass(frozen=True)
class PathPlan:
    """A path profile: ``plan.profile`` is s(t) in m; ``scalar_limits`` are the limits it obeys."""

    plan: AxisPlan
    geometry: PathGeometry
    limits: Limits
    scalar_limits: Limits

    def vector_magnitudes(self, t):
        """|velocity|, |acceleration|, |jerk| of the point at times ``t`` (s), using the
        curvature, curvature-rate and torsion bounds as if attained (exact for a planar curve of
        constant curvature)."""
        g = self.geometry
        x = self.plan.profile.at(t)
        k, kr, w = g.curvature_per_m, g.curvature_rate_per_m2, g.torsion_per_m
        acc = np.hypot(x.a, k * x.v * x.v)
        jt = x.j - k * k * x.v ** 3
        jn = 3.0 * k * x.v * x.a + kr * x.v ** 3
        jerk = np.sqrt(jt * jt + jn * jn + (k * w * x.v ** 3) ** 2)
        return np.abs(x.v), acc, jerk


def scalar_limits(limits: Limits, g: PathGeometry, v_s: float) -> Limits | None:
    """Scalar limits for path speed bound ``v_s`` (m/s), or None if none are positive."""
    k, kr, w = abs(g.curvature_per_m), abs(g.curvature_rate_per_m2), abs(g.torsion_per_m)
    an = k * v_s * v_s
    if an >= limits.a_max:
        return None
    a_s = math.sqrt(limits.a_max ** 2 - an * an)
    jn = 3.0 * k * v_s * a_s + kr * v_s ** 3
    jb = k * w * v_s ** 3
    rest = limits.j_max ** 2 - jn * jn - jb * jb
    if rest <= 0.0:
        return None
    j_s = math.sqrt(rest) - k * k * v_s ** 3
    if j_s <= 0.0:
        return None
    return Limits(v_s, a_s, j_s)


def _check(g: PathGeometry, limits: Limits, axis: str, shape: str):
    if shape not in _SOLVERS:
        raise MotionError(f"{axis}: profile shape {shape!r} is not one of "
                          f"{', '.join(_SOLVERS)}", axis=axis, quantity="shape")
    check_limits(limits, axis)
    for name in ("length_m", "curvature_per_m", "curvature_rate_per_m2", "torsion_per_m"):
        value = getattr(g, name)
        if not math.isfinite(value) or (name == "length_m" and value < 0):
            raise MotionError(f"{axis}: path {name} = {value!r} must be a finite number"
                              + (" >= 0" if name == "length_m" else ""), axis=axis,
                              quantity=name, value=value)


def rest_to_rest_time(distance: float, limits: Limits) -> float:
    """Minimum duration (s) of a jerk-limited move over ``distance`` >= 0 (m) from rest to rest
    under scalar ``limits``: the classic seven-phase profile in closed form (cruise at v_max if
    it is reached; the acceleration limit if it is reached; else a pure jerk profile). Agrees
    with :func:`~fastplan_cli.motion.minimum.reachable_durations` to about 1e-14 relative, at a
    thousandth of its cost."""
    D, V, A, J = distance, limits.v_max, limits.a_max, limits.j_max
    if D <= 0.0:
        return 0.0
    t_acc = V / A + A / J if V * J >= A * A else 2.0 * math.sqrt(V / J)   # rest to v_max
    if D >= V * t_acc:
        return t_acc + D / V
    if D * J * J >= 2.0 * A ** 3:       # the peak speed vp >= A^2/J: a_max is reached
        vp = 0.5 * A * (-A / J + math.sqrt((A / J) ** 2 + 4.0 * D / A))
        return 2.0 * (vp / A + A / J)
    return 4.0 * (D / (2.0 * J)) ** (1.0 / 3.0)


def rest_to_rest(distance: float, limits: Limits) -> Profile:
    """The minimum-duration profile of :func:`rest_to_rest_time` itself: jerk +J, 0, -J, cruise,
    -J, 0, +J (phases absent where the limit is not reached), from rest at 0 to rest at
    ``distance`` >= 0 (m)."""
    D, V, A, J = distance, limits.v_max, limits.a_max, limits.j_max
    if D <= 0.0:
        return Profile.from_phases(State(0.0), [0.0], [0.0])
    tj, ta = (A / J, V / A - A / J) if V * J >= A * A else (math.sqrt(V / J), 0.0)
    if D >= V * (2 * tj + ta):
        tv = D / V - (2 * tj + ta)
    elif D * J * J >= 2.0 * A ** 3:
        vp = 0.5 * A * (-A / J + math.sqrt((A / J) ** 2 + 4.0 * D / A))
        tj, ta, tv = A / J, vp / A - A / J, 0.0
    else:
        tj, ta, tv = (D / (2.0 * J)) ** (1.0 / 3.0), 0.0, 0.0
    return Profile.from_phases(State(0.0), [tj, ta, tj, tv, tj, ta, tj],
                               [J, 0.0, -J, 0.0, -J, 0.0, J],
                               duration=rest_to_rest_time(D, limits))


def _choose(g, limits, v0, v1, axis, shape):
    start, target = State(0.0, v0, 0.0), State(g.length_m, v1, 0.0)
    solvers = _SOLVERS[shape]

    def cost(v_s):
        sl = scalar_limits(limits, g, v_s)
        if sl is None or v_s < max(abs(v0), abs(v1)):
            return math.inf, sl
        if v0 == 0.0 and v1 == 0.0:     # the search only compares durations
            return solvers.rest_to_rest_time(g.length_m, sl), sl
        try:
            return solvers.reachable(start, target, sl, axis=axis).t_min, sl
        except MotionError:
            return math.inf, sl

    hi = limits.v_max
    if scalar_limits(limits, g, hi) is None:
        lo_, hi_ = 0.0, hi
        for _ in range(60):
            mid = 0.5 * (lo_ + hi_)
            lo_, hi_ = (mid, hi_) if scalar_limits(limits, g, mid) is not None else (lo_, mid)
        hi = lo_ * (1 - 1e-9)
    lo = max(abs(v0), abs(v1), 0.3 * hi)
    # Golden-section search on the duration, which is unimodal in Vs in practice (faster cruise
    # against smaller tangential acceleration and jerk budgets).
    r = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    x1, x2 = b - r * (b - a), a + r * (b - a)
    f1, f2 = cost(x1)[0], cost(x2)[0]
    for _ in range(10):
        if f1 <= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - r * (b - a)
            f1 = cost(x1)[0]
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + r * (b - a)
            f2 = cost(x2)[0]
    best = min((cost(x) + (x,) for x in (hi, x1, x2)), key=lambda z: z[0])
    if not math.isfinite(best[0]):
        raise MotionError(f"{axis}: no path speed bound keeps the point within the limits with "
                          f"boundary speeds {v0:.6g}, {v1:.6g} m/s", axis=axis,
                          quantity="speed", value=max(abs(v0), abs(v1)), limit=limits.v_max)
    return best[1], start, target


def path_min_time(geometry: PathGeometry, limits: Limits, *, v0: float = 0.0, v1: float = 0.0,
                  axis: str = "path", shape: str = "optimal") -> PathPlan:
    """Fastest s(t) of the profile shape ``shape`` from s = 0 at speed ``v0`` to s = length at
    speed ``v1`` (m/s), zero path acceleration at both ends, keeping |v|, |a|, |j| of the point
    within ``limits``."""
    _check(geometry, limits, axis, shape)
    sl, start, target = _choose(geometry, limits, v0, v1, axis, shape)
    return PathPlan(_SOLVERS[shape].min_time(start, target, sl, axis=axis), geometry, limits, sl)


def path_fixed_duration(geometry: PathGeometry, limits: Limits, duration_s: float, *,
                        v0: float = 0.0, v1: float = 0.0, axis: str = "path",
                        shape: str = "optimal") -> PathPlan:
    """As :func:`path_min_time` but lasting exactly ``duration_s`` (s)."""
    _check(geometry, limits, axis, shape)
    sl, start, target = _choose(geometry, limits, v0, v1, axis, shape)
    plan = _SOLVERS[shape].fixed_duration(start, target, sl, duration_s, axis=axis)
    return PathPlan(plan, geometry, limits, sl)


class _Solvers(NamedTuple):
    """One profile shape's steps: reachable durations (a Block), the minimum duration, a
    prescribed duration, and the rest-to-rest minimum duration in closed form (what the search
    over the path speed bound compares)."""

    reachable: Callable[..., Block]
    min_time: Callable[..., AxisPlan]
    fixed_duration: Callable[..., AxisPlan]
    rest_to_rest_time: Callable[[float, Limits], float]


def _paper_reachable(start: State, target: State, limits: Limits, *, axis: str) -> Block:
    return paper_min_time(start, target, limits, axis=axis).block


_SOLVERS = {
    "optimal": _Solvers(reachable_durations, min_time, fixed_duration, rest_to_rest_time),
    "paper": _Solvers(_paper_reachable, paper_min_time, paper_fixed_duration,
                      paper_rest_to_rest_time)}
