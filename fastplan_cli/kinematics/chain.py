"""Inverse and forward kinematics of the feed support chain (Yao et al. 2020, Eqs. 1, 4-9).

The chain, in the site frame (origin sphere centre, x east, y north, z up; metres):

    control_point = cabin_center + R_C ab_offset                  (P_AB, Eq. 9)
    feed          = control_point + R_C R_AB feed_offset          (Eq. 1 as NOTES.md reads it)
    R_C  = Rz(phi_C) Ry(theta_C) Rz(-phi_C)                       (cabin, torsion fixed at 0)
    R_AB = Rz(alpha) Ry(theta_a) Rx(theta_b) Rz(-alpha)           (A-B rotator, Eq. 5 corrected)
    cable i runs from cabin_center + R_C anchors[i] to towers[i]  (straight chord here)

The feed frame is ``R_C R_AB``; its z axis is the boresight ``s`` (pointing at the source), so
the phase centre on the focal surface is ``-r s``. Everywhere in fastplan the feed axis is the
radial direction ``s = -p / |p|`` of the feed position ``p``: on the focal surface that is the
pointing, and on the straight switch lines (from park, or from a point off the surface) it is
the radial direction the request format prescribes for such points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import rot_x, rot_y, rot_z, rotation_from_vector, tilt_torsion_matrix


@dataclass(frozen=True)
class Geometry:
    """Fixed geometry of the cable robot and rotators, SI units (from the config)."""

    towers: np.ndarray        # (6, 3) cable exit points at the towers, site frame, m
    anchors: np.ndarray       # (6, 3) cable anchor points on the cabin, cabin frame, m
    ab_offset: np.ndarray     # (3,) anchor-plane centre -> A-B centre, cabin frame, m
    feed_offset: np.ndarray   # (3,) A-B centre -> feed phase centre at zero angles, rotator frame, m
    ab_alpha: float           # angle of A axis from the cabin's y axis about z, rad
    cabin_fraction: float     # pose distribution 'fraction': cabin tilt = k x feed tilt


@dataclass(frozen=True)
class Pose:
    """Result of inverse kinematics for N samples (arrays with a leading N axis)."""

    feed: np.ndarray              # (N, 3) feed phase centre, m
    axis: np.ndarray              # (N, 3) feed z axis (unit)
    cabin_rotation: np.ndarray    # (N, 3, 3) R_C
    ab_rotation: np.ndarray       # (N, 3, 3) R_AB
    cabin_tilt_azimuth: np.ndarray  # (N,) rad
    cabin_tilt: np.ndarray        # (N,) rad
    theta_a: np.ndarray           # (N,) rad
    theta_b: np.ndarray           # (N,) rad
    control_point: np.ndarray     # (N, 3) P_AB, m
    cabin_center: np.ndarray      # (N, 3) anchor-plane centre, m
    anchor_points: np.ndarray     # (N, 6, 3) anchors in the site frame, m
    cable_lengths: np.ndarray     # (N, 6) straight chords tower -> anchor, m


def feed_axis(p: np.ndarray) -> np.ndarray:
    """The feed's z axis for feed positions ``p`` (N, 3): the radial direction ``-p/|p|``."""
    return -p / np.linalg.norm(p, axis=-1, keepdims=True)


def cabin_rotation_fraction(axis: np.ndarray, k: float) -> np.ndarray:
    """Cabin orientation for the 'fraction' rule: tilt = k x feed tilt about the same horizontal
    axis, torsion 0.

    Built as a rotation vector ``k theta n`` with ``n = (z x s)/|z x s|``, written as
    ``k (z x s) theta / sin theta``, which is smooth through the zenith where the tilt azimuth
    is undefined (so its derivatives can be taken there too).
    """
    s = axis
    zxs = np.stack([-s[..., 1], s[..., 0], np.zeros_like(s[..., 0])], axis=-1)
    sin_t = np.linalg.norm(zxs, axis=-1)
    theta = np.arctan2(sin_t, s[..., 2])
    small = sin_t < 1e-6
    ratio = np.where(small, 1.0 + theta**2 / 6.0, theta / np.where(small, 1.0, sin_t))
    return rotation_from_vector(k * ratio[..., None] * zxs)


def ab_angles(cabin_rotation: np.ndarray, axis: np.ndarray, alpha: float):
    """A-B rotator angles (rad) that turn the rotator's z axis onto ``axis`` (Eqs. 6-8).

    The boresight of ``R_AB`` is ``Rz(alpha) (cos tB sin tA, -sin tB, cos tA cos tB)``; we solve
    on the direction rotated into the A-B frame with atan2 (NOTES.md: Eq. 8 has a sign slip).
    """
    d = np.einsum("nji,nj->ni", cabin_rotation, axis)   # R_C^T s
    ca, sa = np.cos(alpha), np.sin(alpha)
    dx = ca * d[..., 0] + sa * d[..., 1]                 # Rz(-alpha) d
    dy = -sa * d[..., 0] + ca * d[..., 1]
    dz = d[..., 2]
    theta_b = np.arctan2(-dy, np.hypot(dx, dz))
    theta_a = np.arctan2(dx, dz)
    return theta_a, theta_b


def ab_rotation(theta_a, theta_b, alpha: float) -> np.ndarray:
    """``R_AB = Rz(alpha) Ry(theta_a) Rx(theta_b) Rz(-alpha)`` (Eq. 5 corrected)."""
    theta_a = np.asarray(theta_a, dtype=float)
    al = np.full_like(theta_a, alpha)
    return rot_z(al) @ rot_y(theta_a) @ rot_x(theta_b) @ rot_z(-al)


def inverse(p: np.ndarray, geometry: Geometry, cabin_rotation: np.ndarray | None = None) -> Pose:
    """Inverse kinematics for feed positions ``p`` (N, 3).

    ``cabin_rotation`` overrides the pose-distribution rule (e.g. a tension-optimal rule);
    by default the 'fraction' rule of the geometry applies.
    """
    p = np.atleast_2d(np.asarray(p, dtype=float))
    s = feed_axis(p)
    Rc = cabin_rotation if cabin_rotation is not None else cabin_rotation_fraction(
        s, geometry.cabin_fraction)
    ta, tb = ab_angles(Rc, s, geometry.ab_alpha)
    Rab = ab_rotation(ta, tb, geometry.ab_alpha)
    Rf = Rc @ Rab
    control = p - Rf @ geometry.feed_offset
    center = control - Rc @ geometry.ab_offset
    anchors = center[:, None, :] + np.einsum("nij,kj->nki", Rc, geometry.anchors)
    chords = np.linalg.norm(geometry.towers[None, :, :] - anchors, axis=-1)
    r13, r23, r33 = Rc[:, 0, 2], Rc[:, 1, 2], Rc[:, 2, 2]
    st = np.hypot(r13, r23)
    return Pose(
        feed=p, axis=s, cabin_rotation=Rc, ab_rotation=Rab,
        cabin_tilt_azimuth=np.where(st > 0.0, np.arctan2(r23, r13), 0.0),
        cabin_tilt=np.arctan2(st, r33), theta_a=ta, theta_b=tb,
        control_point=control, cabin_center=center, anchor_points=anchors,
        cable_lengths=chords)


def forward(cabin_center, cabin_tilt_azimuth, cabin_tilt, theta_a, theta_b,
            geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics: feed position (N, 3) and feed z axis (N, 3) from the cabin pose and
    the A-B angles, following the chain written in ``config.json`` and docs/output-format.md."""
    Rc = tilt_torsion_matrix(cabin_tilt_azimuth, cabin_tilt)
    Rab = ab_rotation(theta_a, theta_b, geometry.ab_alpha)
    control = np.asarray(cabin_center) + Rc @ geometry.ab_offset
    Rf = Rc @ Rab
    return control + Rf @ geometry.feed_offset, Rf[..., :, 2]


def tower_lengths(anchor_points: np.ndarray, geometry: Geometry) -> np.ndarray:
    """Chord lengths (N, 6) from anchors in the site frame to the tower exit points."""
    return np.linalg.norm(geometry.towers[None, :, :] - anchor_points, axis=-1)
