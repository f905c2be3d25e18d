"""Several axes to one common duration (paper Eq. 10), each re-planned to exactly that time.

The common duration is the smallest T at or above every axis's minimum that lies outside every
axis's blocked intervals (Ruckig's time synchronisation). The limiting axis is the one whose
minimum or blocked interval set that T.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from fastplan_cli.errors import MotionError
from fastplan_cli.motion.fixed import fixed_duration
from fastplan_cli.motion.minimum import AxisPlan, reachable_durations
from fastplan_cli.motion.profile import Limits, State


@dataclass(frozen=True)
class SyncPlan:
    """Axes planned to one duration ``duration_s`` (s); ``limiting_axis`` set that duration."""

    duration_s: float
    plans: tuple[AxisPlan, ...]
    limiting_axis: str


def common_duration(blocks, names: Sequence[str], at_least_s: float = 0.0) -> tuple[float, str]:
    """Smallest duration (s) >= ``at_least_s`` reachable by every block, and the axis that set it."""
    T, who = at_least_s, "minimum_duration"
    for b, name in zip(blocks, names):
        if b.t_min > T:
            T, who = b.t_min, name
    # Raising T out of one axis's blocked interval can land it in another's; iterate to a
    # fixed point (each pass only moves T up, and there are finitely many interval ends).
    for _ in range(4 * sum(len(b.blocked) for b in blocks) + 1):
        moved = False
        for b, name in zip(blocks, names):
            nxt = b.next_reachable(T)
            if nxt > T:
                T, who, moved = nxt, name, True
        if not moved:
            break
    return T, who


def synchronise(starts: Sequence[State], targets: Sequence[State], limits: Sequence[Limits], *,
                axes: Sequence[str] | None = None, minimum_duration_s: float = 0.0) -> SyncPlan:
    """Plan every axis from ``starts[i]`` to ``targets[i]`` under ``limits[i]`` in one duration.

    ``minimum_duration_s`` (s) raises the common duration when the caller needs more time (the
    planner stretches durations until derived mechanisms fit). Raises :class:`MotionError` as
    the single-axis steps do, naming the axis.
    """
    n = len(starts)
    if not (len(targets) == n and len(limits) == n):
        raise MotionError(f"synchronise: {n} starts, {len(targets)} targets and {len(limits)} "
                          f"limits; give one of each per axis", quantity="axes")
    names = list(axes) if axes is not None else [f"axis{i}" for i in range(n)]
    blocks = [reachable_durations(s, t, lim, axis=name)
              for s, t, lim, name in zip(starts, targets, limits, names)]
    T, who = common_duration(blocks, names, minimum_duration_s)
    plans = tuple(fixed_duration(s, t, lim, T, axis=name)
                  for s, t, lim, name in zip(starts, targets, limits, names))
    return SyncPlan(T, plans, who)
