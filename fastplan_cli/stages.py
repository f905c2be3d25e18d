"""Stages of a plan (Yao et al. 2020, Section 3): the observing segments, and later the start,
termination, switch and hold segments that join them.

A stage takes values (an observation, its sky path, the config) and returns segments.
"""

from __future__ import annotations

import numpy as np

from .paths import ChebyshevPath
from .timeline import AngleState, FeedState, Segment


def sky_feed(path: ChebyshevPath, radius: float):
    """Feed state on the focal surface opposite a direction path: ``p = -r s``."""

    def feed(t_ns: np.ndarray) -> FeedState:
        s = path.evaluate(t_ns)
        return FeedState(-radius * s[0], -radius * s[1], -radius * s[2], -radius * s[3])

    return feed


def constant_angle(value: float):
    def angle(t_ns: np.ndarray) -> AngleState:
        return AngleState.constant(value, np.asarray(t_ns).size)

    return angle


def observe_track(name: str, target, start_ns: int, end_ns: int, path: ChebyshevPath,
                  radius: float, multibeam_angle: float) -> Segment:
    """The observing segment of a track: the feed follows ``-r s(t)`` of the target."""
    n_ra, n_dec = float(target.ra), float(target.dec)

    def sky(t_ns):
        n = np.asarray(t_ns).size
        return np.full(n, n_ra), np.full(n, n_dec)

    return Segment(kind="observe", observation=name, start_ns=start_ns, end_ns=end_ns,
                   feed=sky_feed(path, radius), multibeam=constant_angle(multibeam_angle),
                   sky=sky, limits="observe")
