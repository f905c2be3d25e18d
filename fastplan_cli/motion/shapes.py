"""The profile shapes a plan can be made of, by name (the config's ``profile_shape``).

``optimal``: the time-optimal jerk-limited profiles (:mod:`.minimum`, :mod:`.fixed`,
:mod:`.velocity`, the closed-form rest-to-rest move of :mod:`.path`). ``paper``: the paper's
shape, one triangular acceleration pulse per velocity change and a cruise between (Fig. 6,
Eq. 17; :mod:`.paper`), which falls back to the general solver where a boundary acceleration is
not zero (``AxisPlan.fallback_reason``). A :class:`Shape` gathers one shape's steps so that a
caller picks the shape once and calls the same names whichever it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from fastplan_cli.motion import paper, path
from fastplan_cli.motion.fixed import fixed_duration
from fastplan_cli.motion.minimum import AxisPlan, min_time
from fastplan_cli.motion.profile import Limits, Profile
from fastplan_cli.motion.velocity import velocity_fixed_duration, velocity_min_time


@dataclass(frozen=True)
class Shape:
    """One profile shape's steps, with the signatures of the optimal ones: ``min_time`` and
    ``fixed_duration`` (position interface), ``velocity_min_time`` and
    ``velocity_fixed_duration`` (position free), ``rest_to_rest(distance, limits)`` (the
    fastest move from rest at 0 to rest at ``distance``), and the path form."""

    name: str
    min_time: Callable[..., AxisPlan]
    fixed_duration: Callable[..., AxisPlan]
    velocity_min_time: Callable[..., AxisPlan]
    velocity_fixed_duration: Callable[..., AxisPlan]
    rest_to_rest: Callable[[float, Limits], Profile]

    def path_min_time(self, geometry: path.PathGeometry, limits: Limits, **kw) -> path.PathPlan:
        """:func:`~fastplan_cli.motion.path.path_min_time` in this shape."""
        return path.path_min_time(geometry, limits, shape=self.name, **kw)

    def path_fixed_duration(self, geometry: path.PathGeometry, limits: Limits, duration_s: float,
                            **kw) -> path.PathPlan:
        """:func:`~fastplan_cli.motion.path.path_fixed_duration` in this shape."""
        return path.path_fixed_duration(geometry, limits, duration_s, shape=self.name, **kw)


OPTIMAL = Shape("optimal", min_time, fixed_duration, velocity_min_time, velocity_fixed_duration,
                path.rest_to_rest)
PAPER = Shape("paper", paper.paper_min_time, paper.paper_fixed_duration,
              paper.paper_velocity_min_time, paper.paper_velocity_fixed_duration,
              paper.paper_rest_to_rest)
SHAPES = {s.name: s for s in (OPTIMAL, PAPER)}
