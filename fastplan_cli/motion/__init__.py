"""Jerk-limited motion profiles for one axis, several synchronised axes and a geometric path.

Mirrors Ruckig's separation: :mod:`profile` (data and vectorised evaluation), :mod:`minimum`
(step 1: minimum duration and blocked durations), :mod:`fixed` (step 2: a prescribed duration),
plus :mod:`paper` (the paper's triangular-pulse shape, Eq. 17), :mod:`shapes` (the shapes by
name), :mod:`sync` (Eq. 10), :mod:`velocity` (velocity interface) and :mod:`path` (vector limits
along a curve).
See DESIGN.md beside this file.
"""

from fastplan_cli.motion.fixed import fixed_duration
from fastplan_cli.motion.minimum import AxisPlan, Block, min_time, reachable_durations
from fastplan_cli.motion.paper import (FALLBACK, paper_fixed_duration, paper_min_time,
                                       paper_rest_to_rest, paper_rest_to_rest_time,
                                       paper_velocity_fixed_duration, paper_velocity_min_time)
from fastplan_cli.motion.path import (PathGeometry, PathPlan, path_fixed_duration, path_min_time,
                                      rest_to_rest, scalar_limits)
from fastplan_cli.motion.profile import Extrema, Limits, Profile, Samples, State
from fastplan_cli.motion.shapes import SHAPES, Shape
from fastplan_cli.motion.sync import SyncPlan, common_duration, synchronise
from fastplan_cli.motion.velocity import velocity_fixed_duration, velocity_min_time

__all__ = [
    "FALLBACK", "SHAPES", "AxisPlan", "Block", "Extrema", "Limits", "PathGeometry", "PathPlan",
    "Profile", "Samples", "Shape", "State", "SyncPlan", "common_duration", "fixed_duration",
    "min_time", "paper_fixed_duration", "paper_min_time", "paper_rest_to_rest",
    "paper_rest_to_rest_time", "paper_velocity_fixed_duration", "paper_velocity_min_time",
    "path_fixed_duration", "path_min_time", "reachable_durations", "rest_to_rest",
    "scalar_limits", "synchronise", "velocity_fixed_duration", "velocity_min_time",
]
