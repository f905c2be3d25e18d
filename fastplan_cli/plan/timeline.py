"""A plan is a sequence of contiguous segments with integer-ns bounds, each able to evaluate the
feed's exact state (and the multibeam angle's) at any instant inside it.

Time base: integer ns since the Unix epoch (UTC) at the edges; float seconds inside a segment's
maths, measured from the segment's own start.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..units import NS

# Segment kind -> the config's feed-limit set that applies to it (config key
# feed_limits.<set>); SEGMENT_KINDS in this order is the MCAP schemas' enum.
LIMIT_SET = {"observe": "observe", "start": "start", "termination": "termination",
             "switch_line": "switch", "switch_focal": "switch", "hold": "observe",
             "transition": "transition"}
SEGMENT_KINDS = tuple(LIMIT_SET)


@dataclass(frozen=True)
class FeedState:
    """Feed phase centre position (m) and its first three derivatives, each (N, 3)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray


@dataclass(frozen=True)
class AngleState:
    """A scalar mechanism angle (rad) and its derivatives, each (N,)."""

    angle: np.ndarray
    rate: np.ndarray
    accel: np.ndarray
    jerk: np.ndarray

    @classmethod
    def constant(cls, value: float, n: int) -> "AngleState":
        z = np.zeros(n)
        return cls(np.full(n, value), z, z, z)


class Evaluator(Protocol):
    """A segment's feed, multibeam or sky state at integer-ns instants."""

    def at(self, t_ns): ...


@dataclass(frozen=True)
class Segment:
    """One piece of the plan, valid on ``[start_ns, end_ns)``.

    Its evaluators (plan/evaluators.py, frozen values): ``feed.at(t_ns)`` gives the feed's
    exact state; ``sky.at(t_ns)`` the ICRS (ra, dec) of the beam centre on observing segments
    (else None); ``multibeam.at(t_ns)`` the multibeam angle state.
    ``kind`` is one of :data:`SEGMENT_KINDS`; :attr:`limits` names the feed-limit set of the
    config that applies to it. ``info`` carries what a reader of the plan wants to know (e.g. which mechanism set the
    duration of a switch). ``trace``: the cabin-centre acceleration the suspension model was
    given for it (plan/vibration.py), when the plan models one.
    """

    kind: str
    observation: str
    start_ns: int
    end_ns: int
    feed: Evaluator
    multibeam: Evaluator
    sky: Evaluator | None = None
    label: str | None = None
    row: int | None = None
    info: dict = field(default_factory=dict)
    trace: object = None

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / NS

    @property
    def limits(self) -> str:
        """The config's feed-limit set for this kind of segment (:data:`LIMIT_SET`)."""
        return LIMIT_SET[self.kind]


@dataclass(frozen=True)
class Plan:
    """Segments in time order, contiguous, and the sample grid they are written on."""

    segments: tuple[Segment, ...]
    period_ns: int
    metadata: dict
    eop: dict = field(default_factory=dict)   # observation name -> Earth orientation used
    warnings: tuple[str, ...] = ()    # for the user: what the plan had to assume
    vibration: object = None    # the modelled residual (plan/vibration.py Residuals) or None

    @property
    def start_ns(self) -> int:
        return self.segments[0].start_ns

    @property
    def end_ns(self) -> int:
        return self.segments[-1].end_ns

    def grid(self) -> tuple[int, int]:
        """First sample instant and number of samples: whole multiples of the period since the
        Unix epoch, from the first at or after the plan's start to the last at or before its
        end."""
        first = -(-self.start_ns // self.period_ns) * self.period_ns
        last = (self.end_ns // self.period_ns) * self.period_ns
        return first, max(0, (last - first) // self.period_ns + 1)

    def segment_index(self, t_ns: np.ndarray) -> np.ndarray:
        """Index of the segment of each instant; a boundary instant belongs to the later
        segment, and the plan's end instant to the last."""
        starts = np.array([s.start_ns for s in self.segments], dtype=np.int64)
        return np.clip(np.searchsorted(starts, t_ns, side="right") - 1, 0, len(starts) - 1)
