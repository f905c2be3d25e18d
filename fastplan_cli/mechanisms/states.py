"""Every mechanism's state along a feed trajectory: pose by inverse kinematics, and the first
three time derivatives of the cable chords, the A-B angles and the cabin orientation.

Used by the planner for the written setpoints and by the stages to check derived mechanism
limits while they choose segment durations.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from . import chain
from .rates import stencil_derivatives, stencil_points

STENCIL_S = 0.05   # step of the Taylor stencil, s (rates.py says why this small)
BLOCK = 4096      # samples per pass: the seven stencil points' temporaries stay small


@dataclass(frozen=True)
class MechanismStates:
    """Every mechanism's state at N samples of a feed trajectory (:func:`mechanism_states`)."""

    pose: chain.Pose
    cable: np.ndarray         # (4, N, 6) chord lengths and three derivatives, m, m/s, ...
    ab: np.ndarray            # (4, N, 2) theta_a, theta_b and three derivatives, rad, rad/s ...
    cabin_omega: np.ndarray   # (N, 3) |angular velocity|, |ang. acceleration|, |ang. jerk|
    cabin_rates: np.ndarray   # (3, N, 3) the same as vectors (site frame), rad/s, rad/s^2, ...
    cabin_accel: np.ndarray   # (N, 3) acceleration of the cabin centre, site frame, m/s^2
    # With ``masses``: the cabin anchors (7, N, 6, 3) and the centre of mass (7, N, 3) at the
    # Taylor-stencil points (index 3: the samples), for the ropes' rates (statics.rope_rates).
    stencil_anchors: np.ndarray | None = None
    stencil_com: np.ndarray | None = None


def _vee(M: np.ndarray) -> np.ndarray:
    return 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                           M[:, 1, 0] - M[:, 0, 1]], axis=1)


def mechanism_states(p, v, a, j, geometry: chain.Geometry, rule, masses=None) -> MechanismStates:
    """Inverse kinematics at feed positions ``p`` (N, 3) with exact rates from the feed's
    velocity, acceleration and jerk. ``rule``: the pose distribution, an object with
    ``cabin_rotation(p)`` (:mod:`.pose`); ``masses`` (a :class:`.statics.MassModel`): also
    keep the anchors and the centre of mass at the stencil points."""
    p = np.asarray(p, dtype=float)
    n = p.shape[0]
    if n > BLOCK:
        parts = [mechanism_states(p[k:k + BLOCK], v[k:k + BLOCK], a[k:k + BLOCK],
                                  j[k:k + BLOCK], geometry, rule, masses)
                 for k in range(0, n, BLOCK)]
        pose = chain.Pose(**{f.name: np.concatenate([getattr(m.pose, f.name) for m in parts])
                             for f in fields(chain.Pose)})
        stencil = (None, None) if masses is None else tuple(
            np.concatenate([getattr(m, f) for m in parts], axis=1)
            for f in ("stencil_anchors", "stencil_com"))
        return MechanismStates(pose, np.concatenate([m.cable for m in parts], axis=1),
                               np.concatenate([m.ab for m in parts], axis=1),
                               np.concatenate([m.cabin_omega for m in parts]),
                               np.concatenate([m.cabin_rates for m in parts], axis=1),
                               np.concatenate([m.cabin_accel for m in parts]), *stencil)
    q = stencil_points(p, v, a, j, STENCIL_S).reshape(-1, 3)
    # One inverse kinematics over all seven stencil points; the middle one is p itself, so its
    # slice is the pose at the samples.
    full = chain.solve(q, geometry, rule.cabin_rotation(q))
    _, _, Rc_all, ta_all, tb_all, _, _, center_all, _, chords_all = full
    mid = slice(3 * n, 4 * n)
    _, s, Rc, ta, tb, Rab, control, center, _, chords = (x[mid] for x in full)
    anchors = chain.site_anchors(full[8][:, mid])
    r13, r23, r33 = Rc[:, 0, 2], Rc[:, 1, 2], Rc[:, 2, 2]
    st = np.hypot(r13, r23)
    pose = chain.Pose(
        feed=p, axis=s, cabin_rotation=Rc, ab_rotation=Rab,
        cabin_tilt_azimuth=np.where(st > 0.0, np.arctan2(r23, r13), 0.0),
        cabin_tilt=np.arctan2(st, r33), theta_a=ta, theta_b=tb, control_point=control,
        cabin_center=center, anchor_points=anchors, cable_lengths=chords)
    vals = np.concatenate([chords_all, ta_all[:, None], tb_all[:, None], Rc_all.reshape(-1, 9),
                           center_all], axis=1).reshape(7, n, 20)
    _, c1, c2, c3 = stencil_derivatives(vals, STENCIL_S)
    cable = np.stack([pose.cable_lengths, c1[:, :6], c2[:, :6], c3[:, :6]])
    ab = np.stack([np.stack([pose.theta_a, pose.theta_b], 1), c1[:, 6:8], c2[:, 6:8],
                   c3[:, 6:8]])
    # Cabin angular velocity, acceleration and jerk (site frame) from derivatives of R_C:
    # w^ = R' R^T; w' = vee(R'' R^T) and w'' = vee(R''' R^T + R'' R'^T) (the other terms of
    # the product rule are symmetric and drop out of the skew part).
    R = pose.cabin_rotation
    R1, R2, R3 = (c[:, 8:17].reshape(-1, 3, 3) for c in (c1, c2, c3))
    Rt = np.swapaxes(R, 1, 2)
    w = _vee(R1 @ Rt)
    w1 = _vee(R2 @ Rt)
    w2 = _vee(R3 @ Rt + R2 @ np.swapaxes(R1, 1, 2))
    rates = np.stack([w, w1, w2])
    omega = np.linalg.norm(rates, axis=2).T
    accel = c2[:, 17:20]
    if masses is None:
        return MechanismStates(pose, cable, ab, omega, rates, accel)
    k = full[8].shape[-1]
    anchors_all = np.moveaxis(full[8], 0, -1).reshape(7, n, k, 3)
    com_all = masses.center_of_mass(full[7], Rc_all, full[5]).reshape(7, n, 3)
    return MechanismStates(pose, cable, ab, omega, rates, accel, anchors_all, com_all)
