"""Every mechanism's state along a feed trajectory: pose by inverse kinematics, and the first
three time derivatives of the cable chords, the A-B angles and the cabin orientation.

Used by the planner for the written setpoints and by the stages to check derived mechanism
limits while they choose segment durations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import chain
from .rates import taylor_derivatives

STENCIL_S = 1.0   # step of the Taylor stencil (rates.py), s


@dataclass(frozen=True)
class MechanismStates:
    pose: chain.Pose
    cable: np.ndarray         # (4, N, 6) chord lengths and three derivatives, m, m/s, ...
    ab: np.ndarray            # (4, N, 2) theta_a, theta_b and three derivatives, rad, rad/s ...
    cabin_omega: np.ndarray   # (N, 3) |angular velocity|, |ang. acceleration|, |ang. jerk|


def _vee(M: np.ndarray) -> np.ndarray:
    return 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                           M[:, 1, 0] - M[:, 0, 1]], axis=1)


def mechanism_states(p, v, a, j, geometry: chain.Geometry, rule=None) -> MechanismStates:
    """Inverse kinematics at feed positions ``p`` (N, 3) with exact rates from the feed's
    velocity, acceleration and jerk. ``rule``: an object with ``cabin_rotation(p)`` (the pose
    distribution); None for the geometry's fraction rule."""

    def rotation(q):
        return None if rule is None else rule.cabin_rotation(q)

    def g(q: np.ndarray) -> np.ndarray:
        pose = chain.inverse(q, geometry, rotation(q))
        return np.concatenate([pose.cable_lengths, pose.theta_a[:, None], pose.theta_b[:, None],
                               pose.cabin_rotation.reshape(-1, 9)], axis=1)

    pose = chain.inverse(p, geometry, rotation(p))
    _, c1, c2, c3 = taylor_derivatives(g, p, v, a, j, STENCIL_S)
    cable = np.stack([pose.cable_lengths, c1[:, :6], c2[:, :6], c3[:, :6]])
    ab = np.stack([np.stack([pose.theta_a, pose.theta_b], 1), c1[:, 6:8], c2[:, 6:8],
                   c3[:, 6:8]])
    # Cabin angular velocity, acceleration and jerk (site frame) from derivatives of R_C:
    # w^ = R' R^T; w' = vee(R'' R^T) and w'' = vee(R''' R^T + R'' R'^T) (the other terms of
    # the product rule are symmetric and drop out of the skew part).
    R = pose.cabin_rotation
    R1, R2, R3 = (c[:, 8:].reshape(-1, 3, 3) for c in (c1, c2, c3))
    Rt = np.swapaxes(R, 1, 2)
    w = _vee(R1 @ Rt)
    w1 = _vee(R2 @ Rt)
    w2 = _vee(R3 @ Rt + R2 @ np.swapaxes(R1, 1, 2))
    omega = np.stack([np.linalg.norm(w, axis=1), np.linalg.norm(w1, axis=1),
                      np.linalg.norm(w2, axis=1)], axis=1)
    return MechanismStates(pose, cable, ab, omega)
