"""Cable statics of the feed cabin: the six tensions that hold it still, with straight cables and
with heavy elastic cables (catenaries, see :mod:`.catenary`).

Frames and signs. Everything is in the site frame (origin sphere centre, x east, y north, z up;
m, N, kg). Cable ``i`` runs from its cabin anchor ``r_i`` to its tower exit point ``t_i``; a
straight cable pulls the cabin along ``u_i = (t_i - r_i)/|t_i - r_i|``. Moments are taken about
the cabin's centre of mass ``c``, so the weight ``-m g z`` puts no moment on the cabin and
equilibrium reads

    sum_i F_i = m g z,    sum_i (r_i - c) x F_i = 0,

with ``F_i`` the force cable ``i`` puts on the cabin: ``T_i u_i`` for a straight cable, and
``H_i e_i + V_i z`` for a catenary, ``e_i`` the horizontal unit vector from anchor to tower
(the catenary lies in the vertical plane through its ends). Only the cabin is balanced here:
the feed, A-B rotator and everything else carried must be in ``mass`` and ``center_of_mass``.

Gravity. ``G_STANDARD`` (9.80665 m/s^2) is the default. The normal gravity at FAST (25.65 deg N,
1110 m) is about 9.7866 m/s^2, 0.2 % less; pass it as ``g`` where that matters. The rope weight
per metre uses the same ``g``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InfeasibleError
from .catenary import Catenary, end_offsets, end_offsets_jacobian
from .._arrays import unique

G_STANDARD = 9.80665  # m/s^2
# catenary_statics(stride=...) for the samples of a plan: one sample in ten solved from the
# straight cables (a second apart at 10 Hz), the others warm-started by interpolation, which
# leaves one Newton step for nearly all of them.
TRAJECTORY_STRIDE = 10


@dataclass(frozen=True)
class Rope:
    """Cable properties (the defaults are assumptions: 46 mm steel rope, fast-facts.md)."""

    mass_per_length: float = 10.0   # kg per m of unstrained rope
    stiffness: float = 1.0e8        # EA, N


def center_of_mass(cabin_center: np.ndarray, cabin_rotation: np.ndarray,
                   com_offset: np.ndarray) -> np.ndarray:
    """Cabin centre of mass in the site frame (N, 3), m, from the anchor-plane centre
    ``cabin_center`` (N, 3), ``R_C`` (N, 3, 3) and the offset (3,) in the cabin frame, m."""
    return np.asarray(cabin_center) + np.einsum("nij,j->ni", cabin_rotation,
                                                np.asarray(com_offset, dtype=float))


@dataclass(frozen=True)
class Part:
    """One body the cables carry: its mass (kg) and the position of its centre of mass (3,), m,
    in the cabin frame from the anchor-plane centre (``frame = "cabin"``) or in the A-B
    rotator's frame from the A-B centre (``frame = "rotator"``: it turns with the A-B angles)."""

    name: str
    mass: float
    position: tuple
    frame: str


@dataclass(frozen=True)
class MassModel:
    """Everything the six cables carry, as parts (Yao et al. 2018's "time-varying barycenter":
    the parts below the A-B rotator swing with its angles, so the centre of mass moves).

    In the cabin frame the centre of mass is ``fixed + R_AB rotating`` with
    ``fixed = (sum_cabin m r + m_rotator ab_offset) / M`` and
    ``rotating = sum_rotator m r / M`` (``ab_offset``: anchor-plane centre -> A-B centre)."""

    parts: tuple
    ab_offset: tuple

    @property
    def total(self) -> float:
        """Total mass, kg."""
        return float(sum(p.mass for p in self.parts))

    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """``(fixed, rotating)`` (3,) each, m (class docstring)."""
        fixed, rotating = np.zeros(3), np.zeros(3)
        for p in self.parts:
            if p.frame == "cabin":
                fixed += p.mass * np.asarray(p.position, float)
            else:
                fixed += p.mass * np.asarray(self.ab_offset, float)
                rotating += p.mass * np.asarray(p.position, float)
        return fixed / self.total, rotating / self.total

    def center_of_mass(self, cabin_center: np.ndarray, cabin_rotation: np.ndarray,
                       ab_rotation: np.ndarray) -> np.ndarray:
        """Centre of mass (N, 3) in the site frame, m, from the anchor-plane centre (N, 3),
        ``R_C`` and ``R_AB`` (N, 3, 3)."""
        fixed, rotating = self.offsets()
        inner = fixed + np.einsum("nij,j->ni", ab_rotation, rotating)
        return np.asarray(cabin_center) + np.einsum("nij,nj->ni", cabin_rotation, inner)

    def to_json(self) -> list:
        return [{"name": p.name, "mass": p.mass, "position": list(p.position),
                 "frame": p.frame} for p in self.parts]


def _moment_arms(anchor_points, com):
    return np.asarray(anchor_points, float) - np.asarray(com, float)[:, None, :]


def structure_matrix(anchor_points: np.ndarray, towers: np.ndarray,
                     center_of_mass: np.ndarray) -> np.ndarray:
    """(N, 6, 6) matrix whose column ``i`` is the wrench (force; moment about the centre of
    mass) of a unit tension in straight cable ``i``. ``anchor_points`` (N, 6, 3), ``towers``
    (6, 3), ``center_of_mass`` (N, 3), m."""
    d = np.asarray(towers, float)[None] - np.asarray(anchor_points, float)
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    m = np.cross(_moment_arms(anchor_points, center_of_mass), u)
    return np.concatenate([u, m], axis=-1).swapaxes(-1, -2)


def _weight_wrench(n, mass, g):
    wrench = np.zeros((n, 6))
    wrench[:, 2] = mass * g
    return wrench


def straight_tensions(anchor_points: np.ndarray, towers: np.ndarray,
                      center_of_mass: np.ndarray, mass: float,
                      g: float = G_STANDARD) -> np.ndarray:
    """Tensions (N, 6), N, in six massless straight cables that hold the cabin of ``mass`` (kg)
    in equilibrium: one 6x6 solve per sample. A negative value means that cable would have to
    push. Raises ``numpy.linalg.LinAlgError`` at a singular configuration."""
    A = structure_matrix(anchor_points, towers, center_of_mass)
    rhs = _weight_wrench(A.shape[0], mass, g)
    return np.linalg.solve(A, rhs[..., None])[..., 0]


def straight_unstrained_length(chord_length, tension, stiffness):
    """Unstrained length (m) of a massless elastic cable of chord ``chord_length`` (m) under
    ``tension`` (N): ``chord / (1 + T/EA)``."""
    return np.asarray(chord_length) / (1.0 + np.asarray(tension) / stiffness)


def cabin_wrench(anchor_points: np.ndarray, center_of_mass: np.ndarray,
                 cable_forces: np.ndarray, mass: float, g: float = G_STANDARD) -> np.ndarray:
    """Net force (N) and moment about the centre of mass (N m) on the cabin, (N, 6), from the
    forces the cables put on it, ``cable_forces`` (N, 6, 3), and its weight. Zero in
    equilibrium."""
    f = np.sum(cable_forces, axis=1)
    f[:, 2] -= mass * g
    m = np.sum(np.cross(_moment_arms(anchor_points, center_of_mass), cable_forces), axis=1)
    return np.concatenate([f, m], axis=-1)


def relative_wrench_error(wrench: np.ndarray, anchor_points: np.ndarray,
                          center_of_mass: np.ndarray, mass: float,
                          g: float = G_STANDARD) -> np.ndarray:
    """Largest component of a wrench (N, 6) relative to the cabin weight: forces over ``m g``,
    moments over ``m g`` times the largest anchor distance from the centre of mass."""
    weight = mass * g
    arm = np.max(np.linalg.norm(_moment_arms(anchor_points, center_of_mass), axis=-1), axis=-1)
    return np.maximum(np.max(np.abs(wrench[:, :3]), axis=-1) / weight,
                      np.max(np.abs(wrench[:, 3:]), axis=-1) / (weight * arm))


@dataclass(frozen=True)
class CableStatics:
    """Catenary equilibrium for N samples; arrays (N, 6) unless stated, SI units."""

    cabin_tension: np.ndarray       # N, at the cabin anchor
    tower_tension: np.ndarray       # N, at the tower exit point
    horizontal_force: np.ndarray    # H, N
    vertical_force: np.ndarray      # V at the cabin end, N (up on the cabin positive)
    unstrained_length: np.ndarray   # L0, m: what the winch has paid out beyond the exit point
    arc_length: np.ndarray          # stretched length along the rope, m
    chord_length: np.ndarray        # straight distance anchor - tower, m
    sag: np.ndarray                 # largest vertical chord-to-rope distance, m
    cabin_angle: np.ndarray         # rope below the chord at the cabin, rad
    cabin_forces: np.ndarray        # (N, 6, 3) force each rope puts on the cabin, N
    iterations: np.ndarray          # (N,) Newton iterations of the cabin balance
    residual: np.ndarray            # (N,) final relative wrench error (see relative_wrench_error)
    catenary: Catenary              # the ropes themselves, arrays (N, 6)


def _cable_spans(anchor_points, towers):
    d = np.asarray(towers, float)[None] - np.asarray(anchor_points, float)
    l = np.hypot(d[..., 0], d[..., 1])
    e = np.zeros_like(d)
    e[..., 0], e[..., 1] = d[..., 0] / l, d[..., 1] / l
    return l, d[..., 2], e


def catenary_statics(anchor_points: np.ndarray, towers: np.ndarray,
                     center_of_mass: np.ndarray, mass: float, rope: Rope = Rope(),
                     g: float = G_STANDARD, initial: Catenary | None = None,
                     tol: float = 1e-10, max_iter: int = 30,
                     max_dip: float | None = 10.0, strict: bool = True,
                     stride: int | None = None) -> CableStatics:
    """Cabin equilibrium with six heavy elastic cables, all N samples at once.

    ``anchor_points`` (N, 6, 3), ``towers`` (6, 3), ``center_of_mass`` (N, 3) in m; ``mass`` in
    kg. Unknowns per sample: each rope's ``(H_i, V_i, L0_i)``, 18 in all; equations: the 6
    balance equations (linear in ``H, V``) and the 12 end-point conditions of the ropes
    (Irvine's equations). Newton on all 18 with the analytic Jacobian, reduced per sample to a
    6x6 solve for the six ``dL0`` by eliminating each rope's 2x2 block, i.e. the six unstrained
    lengths are the unknowns, as for a winch. Samples are independent and solved together.

    ``initial``: a previous solution (e.g. the neighbouring samples of a trajectory) to start
    from; by default each sample starts from the straight-cable tensions, with ``L0`` from the
    chord, the elastic strain and the parabolic arc excess (so do samples whose ``initial`` is
    not finite). ``stride``: the samples are consecutive points of a trajectory; every
    ``stride``-th (and the last) is solved first from the straight cables, and the others start
    from the linear interpolation of its ``H, V, L0``, which leaves one or two Newton steps
    instead of five (samples that fail from there are solved again from the straight cables).
    The solution is the same to the tolerances below. Converged when the balance is met to
    ``tol`` relative to the cabin weight (see :func:`relative_wrench_error`) and every rope's
    ends to 1e-11 of its chord.

    Raises :class:`InfeasibleError` if a sample does not converge (typically a cable would have
    to push), or if a rope's lowest point lies more than ``max_dip`` (m; None: no check) below
    its cabin anchor. Where the straight-cable balance needs a pushing cable, Newton can still
    find a catenary "equilibrium" in which that rope hangs in a loop hundreds of metres deep
    whose weight pulls the cabin down; it solves the equations but no winch would pay out such
    a rope. With the default ropes and pose rule every rope rises from the cabin; ropes 2.5 times
    heavier leave it nearly level and dip by up to about a metre. The 10 m default rejects the
    loops, which dip by hundreds of metres, and is not a design limit. With ``strict=False``
    nothing is raised: such samples come back as NaN (for exploring where poses fail).
    """
    r = np.asarray(anchor_points, float)
    com = np.asarray(center_of_mass, float)
    n = r.shape[0]
    if stride is not None and initial is None and n > 2 * stride:
        return _along(r, towers, com, mass, rope, g, tol, max_iter, max_dip, strict, stride)
    w = rope.mass_per_length * g
    EA = rope.stiffness
    l, h, e = _cable_spans(r, towers)
    chord = np.hypot(l, h)
    rho = _moment_arms(r, com)
    zhat = np.zeros_like(e)
    zhat[..., 2] = 1.0
    # Balance equations B_h H + B_v V = W: columns are the wrenches of unit H and unit V.
    Bh = np.concatenate([e, np.cross(rho, e)], axis=-1).swapaxes(-1, -2)
    Bv = np.concatenate([zhat, np.cross(rho, zhat)], axis=-1).swapaxes(-1, -2)
    target = _weight_wrench(n, mass, g)
    weight = mass * g
    arm = np.max(np.linalg.norm(rho, axis=-1), axis=-1)
    scale = np.concatenate([np.full((n, 3), weight), np.repeat((weight * arm)[:, None], 3, 1)],
                           axis=1)

    H, V, L0 = _starting_point(initial, r, towers, com, mass, g, l, h, chord, w, EA)
    H, V, L0, its, failed, x, z, arc = _newton(H, V, L0, w, EA, l, h, chord, Bh, Bv, target,
                                                scale, weight, tol, max_iter, strict)
    cat = Catenary(H, V, L0, np.full_like(H, w), np.full_like(H, EA), np.repeat(its[:, None], 6, 1))
    if max_dip is not None:
        failed = _check_dip(cat, V, max_dip, strict, failed)
    # What the Catenary properties give, from the last evaluation (x, z, arc are those of the
    # final H, V, L0): the span is (x, z), and only the sag needs one more point on the rope.
    w_safe = w if w > 0.0 else 1.0
    s_star = np.clip((H * z / x - V) / w_safe, 0.0, L0) if w > 0.0 else np.zeros_like(L0)
    xs, zs = end_offsets(H, V, s_star, w, EA)
    derived = dict(cabin_tension=np.hypot(H, V), tower_tension=np.hypot(H, V + w * L0),
                   arc_length=arc, sag=z / x * xs - zs,
                   cabin_angle=np.arctan2(z, x) - np.arctan2(V, H))
    if failed.any():
        H, V, L0 = (np.where(failed[:, None], np.nan, x) for x in (H, V, L0))
        cat = Catenary(H, V, L0, cat.weight, cat.stiffness, cat.iterations)
        derived = {k: np.where(failed[:, None], np.nan, v) for k, v in derived.items()}
    forces = H[..., None] * e + V[..., None] * zhat
    residual = relative_wrench_error(cabin_wrench(r, com, forces, mass, g), r, com, mass, g)
    return CableStatics(
        horizontal_force=H, vertical_force=V, unstrained_length=L0, chord_length=chord,
        cabin_forces=forces, iterations=its, residual=residual, catenary=cat, **derived)


def _starting_point(initial, r, towers, com, mass, g, l, h, chord, w, EA):
    """``H, V, L0`` to start Newton from: ``initial`` where it is finite, else the straight
    cables' tensions with ``L0`` from the chord, the elastic strain and the parabolic arc
    excess."""
    n = r.shape[0]
    weight = mass * g
    if initial is None:
        cold = np.ones(n, dtype=bool)
        H = V = L0 = np.zeros((n, 6))
    else:
        H = np.array(initial.horizontal_force, float)
        V = np.array(initial.vertical_force, float)
        L0 = np.array(initial.unstrained_length, float)
        cold = ~np.all(np.isfinite(H) & np.isfinite(V) & np.isfinite(L0), axis=-1)
    if cold.any():
        rc = r if cold.all() else r[cold]
        T = straight_tensions(rc, towers, com[cold], mass, g)
        T = np.where(T > 0.0, T, 0.1 * weight)
        lc, cc = l[cold], chord[cold]
        H, V, L0 = H.copy(), V.copy(), L0.copy()
        H[cold], V[cold] = T * lc / cc, T * h[cold] / cc
        L0[cold] = (cc + w * w * lc * lc * cc / (24.0 * T * T)) / (1.0 + T / EA)
    return H, V, L0


def _newton(H, V, L0, w, EA, l, h, chord, Bh, Bv, target, scale, weight, tol, max_iter,
            strict):
    """Newton on the 18 unknowns of every sample (:func:`catenary_statics`): returns ``H, V,
    L0``, the iterations per sample, the samples that failed (``strict=False``) and the last
    evaluation's span ``x, z`` and arc length."""
    n = H.shape[0]
    its = np.zeros(n, dtype=int)
    failed = np.zeros(n, dtype=bool)
    len_tol = 1e-11 * chord
    for it in range(max_iter + 1):
        x, z, jac, arc = end_offsets_jacobian(H, V, L0, w, EA)
        rx, rz = x - l, z - h
        r_eq = np.einsum("nij,nj->ni", Bh, H) + np.einsum("nij,nj->ni", Bv, V) - target
        ok_eq = np.all(np.abs(r_eq) <= tol * scale, axis=-1)
        ok_len = np.all(np.maximum(np.abs(rx), np.abs(rz)) <= len_tol, axis=-1)
        todo = ~(ok_eq & ok_len)
        if not todo.any():
            break
        if it == max_iter and not strict:
            failed = todo
            break
        if it == max_iter:
            bad = np.flatnonzero(todo)
            # The step limit keeps H > 0, so a sample whose balance needs a pushing cable
            # ends up stuck with one H collapsing towards zero; say so.
            slack = np.min(H[bad], axis=-1) < 1e-3 * weight
            why = (f"a cable goes slack (would have to push) at {int(slack.sum())} of them; "
                   "move the centre of mass or change the cabin tilt" if slack.any()
                   else "raise max_iter or start from a nearby solution")
            raise InfeasibleError(
                f"cable statics: the catenary balance did not converge in {max_iter} Newton "
                f"iterations at {bad.size} sample(s), first at sample {bad[0]}; {why}",
                mechanism="cables", quantity="catenary equilibrium")
        dH, dV, dL = _newton_step(jac, Bh, Bv, rx, rz, r_eq)
        # One step length per sample, so that the Newton direction is kept; it only bites
        # when a step would more than halve some H (far from equilibrium).
        t = np.min(np.where(H + dH < 0.5 * H, -0.5 * H / np.minimum(dH, -1e-300), 1.0), axis=-1)
        t = np.where(todo, t, 0.0)[:, None]
        H, V, L0 = H + t * dH, V + t * dV, L0 + t * dL
        its = its + todo
    return H, V, L0, its, failed, x, z, arc


def _check_dip(cat, V, max_dip, strict, failed):
    """Refuse (``strict``) or mark as failed the samples with a rope hanging more than
    ``max_dip`` below its cabin anchor."""
    # The lowest point lies below the anchor only where a rope leaves the cabin downwards.
    dip = cat.dip if np.any(V < 0.0) else np.zeros_like(V)
    if not strict:
        failed |= np.any(dip > max_dip, axis=-1)
    elif np.any(dip > max_dip):
        bad = np.flatnonzero(np.any(dip > max_dip, axis=-1))
        raise InfeasibleError(
            f"cable statics: at {bad.size} sample(s), first at sample {bad[0]}, a rope "
            f"hangs {np.max(dip):.4g} m below its cabin anchor (limit {max_dip} m): the "
            "balance there needs a slack loop of rope pulling the cabin down, because "
            "straight cables would have to push; change the cabin tilt or the centre of "
            "mass", mechanism="cables", quantity="rope dip below the cabin anchor",
            value=float(np.max(dip)), limit=max_dip)
    return failed


def _newton_step(jac, Bh, Bv, rx, rz, r_eq):
    """``(dH, dV, dL0)`` that zero the linearised rope-end residuals ``rx, rz`` (N, 6) and
    balance residual ``r_eq`` (N, 6): each rope's 2x2 block eliminated, leaving one 6x6 solve
    per sample for the six ``dL0`` (``jac`` as :func:`.catenary.end_jacobian` gives it)."""
    lH, lV, lL, hH, hV, hL = jac
    det = lH * hV - lV * hH
    aH = -(hV * rx - lV * rz) / det
    aV = -(-hH * rx + lH * rz) / det
    bH = -(hV * lL - lV * hL) / det
    bV = -(-hH * lL + lH * hL) / det
    M = Bh * bH[:, None, :] + Bv * bV[:, None, :]
    rhs = -r_eq - np.einsum("nij,nj->ni", Bh, aH) - np.einsum("nij,nj->ni", Bv, aV)
    dL = np.linalg.solve(M, rhs[..., None])[..., 0]
    return aH + bH * dL, aV + bV * dL, dL


def _balance(r, towers, com):
    """Spans ``l, h`` (N, 6) and the balance matrices ``Bh, Bv`` (N, 6, 6) of unit ``H`` and
    ``V`` for anchors ``r`` (N, 6, 3) and centre of mass ``com`` (N, 3)."""
    l, h, e = _cable_spans(r, towers)
    rho = _moment_arms(r, com)
    zhat = np.zeros_like(e)
    zhat[..., 2] = 1.0
    Bh = np.concatenate([e, np.cross(rho, e)], axis=-1).swapaxes(-1, -2)
    Bv = np.concatenate([zhat, np.cross(rho, zhat)], axis=-1).swapaxes(-1, -2)
    return l, h, Bh, Bv


@dataclass(frozen=True)
class RopeRates:
    """Time derivatives of the ropes' equilibrium along a trajectory; arrays (N, 6), SI."""

    payout_rate: np.ndarray         # dL0/dt, m/s: what the winch pays out (+) or reels in (-)
    payout_accel: np.ndarray        # d2L0/dt2, m/s^2
    tower_tension_rate: np.ndarray  # d/dt of the tower-end tension, N/s
    winch_power: np.ndarray         # tower-end tension x payout rate, W (+: the rope pulls
    #                                 the winch round, which brakes)


def rope_rates(res: CableStatics, anchors: np.ndarray, towers: np.ndarray, com: np.ndarray,
               mass: float, rope: Rope, g: float, h: float) -> RopeRates:
    """Payout rate and acceleration and tower-end tension rate of the equilibrium ``res`` at N
    samples, from the cabin's geometry at the seven Taylor-stencil points of each sample
    (:mod:`.rates`: ``anchors`` (7, N, 6, 3), ``com`` (7, N, 3), step ``h`` s; index 3 is the
    sample itself).

    The implicit-function theorem on the equilibrium ``F(X, g(t)) = 0`` (X = the ropes'
    ``H, V, L0``): ``F_X X' = -d/dt F(X0, g(t))`` and ``F_X X'' = -d2/dt2 F(X0 + t X', g(t))``,
    the time derivatives taken by the stencil's central differences of ``F`` (exact to
    O(h^6) and O(h^6) for these, the same stencil as every other rate) and ``F_X`` the Newton
    Jacobian at the solution: two linear solves per sample, no further Newton iterations.
    """
    from .rates import stencil_derivatives
    w = rope.mass_per_length * g
    EA = rope.stiffness
    H, V, L0 = res.horizontal_force, res.vertical_force, res.unstrained_length
    geo = [_balance(anchors[k], towers, com[k]) for k in range(7)]
    target = _weight_wrench(H.shape[0], mass, g)
    x0, z0, jac, _ = end_offsets_jacobian(H, V, L0, w, EA)
    _, _, Bh0, Bv0 = geo[3]

    def residual(k, Hk, Vk, Lk, x=None, z=None):
        l, hh, Bh, Bv = geo[k]
        if x is None:
            x, z = end_offsets(Hk, Vk, Lk, w, EA)
        r_eq = np.einsum("nij,nj->ni", Bh, Hk) + np.einsum("nij,nj->ni", Bv, Vk) - target
        return np.stack([x - l, z - hh, r_eq])

    fixed = np.stack([residual(k, H, V, L0, x0, z0) for k in range(7)])
    _, f1, _, _ = stencil_derivatives(fixed, h)
    dH, dV, dL = _newton_step(jac, Bh0, Bv0, f1[0], f1[1], f1[2])
    tau = (np.arange(7) - 3.0) * h
    moving = np.stack([residual(k, H + tau[k] * dH, V + tau[k] * dV, L0 + tau[k] * dL)
                       for k in range(7)])
    _, _, f2, _ = stencil_derivatives(moving, h)
    _, _, ddL = _newton_step(jac, Bh0, Bv0, f2[0], f2[1], f2[2])
    Vt = V + w * L0
    T_top = np.hypot(H, Vt)
    return RopeRates(payout_rate=dL, payout_accel=ddL,
                     tower_tension_rate=(H * dH + Vt * (dV + w * dL)) / T_top,
                     winch_power=T_top * dL)


def _along(r, towers, com, mass, rope, g, tol, max_iter, max_dip, strict, stride):
    """:func:`catenary_statics` of consecutive trajectory samples, warm-started from a coarse
    subset (see its ``stride``)."""
    n = r.shape[0]
    idx = unique(np.append(np.arange(0, n, stride), n - 1))
    kw = dict(tol=tol, max_iter=max_iter)
    coarse = catenary_statics(r[idx], towers, com[idx], mass, rope, g, max_dip=None,
                              strict=False, **kw)
    k = np.arange(n)
    j = np.clip(np.searchsorted(idx, k, side="right") - 1, 0, idx.size - 2)
    u = ((k - idx[j]) / (idx[j + 1] - idx[j]))[:, None]

    def interpolate(x):
        return x[j] * (1.0 - u) + x[j + 1] * u

    c = coarse.catenary
    guess = Catenary(interpolate(c.horizontal_force), interpolate(c.vertical_force),
                     interpolate(c.unstrained_length), c.weight[0], c.stiffness[0], 0)
    res = catenary_statics(r, towers, com, mass, rope, g, initial=guess, max_dip=max_dip,
                           strict=False, **kw)
    failed = ~np.all(np.isfinite(res.unstrained_length), axis=-1)
    if not failed.any():
        return res
    if strict:     # the straight start everywhere, so that the error is the one it raises
        return catenary_statics(r, towers, com, mass, rope, g, max_dip=max_dip, strict=True,
                                **kw)
    again = catenary_statics(r[failed], towers, com[failed], mass, rope, g, max_dip=max_dip,
                             strict=False, **kw)
    return _merge(res, again, failed)


def _merge(res: CableStatics, part: CableStatics, where: np.ndarray) -> CableStatics:
    """``res`` with the samples ``where`` replaced by those of ``part``."""
    from dataclasses import fields, replace

    def put(a, b):
        a = np.array(a)
        a[where] = b
        return a

    cat = replace(res.catenary, **{f.name: put(getattr(res.catenary, f.name),
                                               getattr(part.catenary, f.name))
                                   for f in fields(Catenary)})
    return replace(res, catenary=cat, **{f.name: put(getattr(res, f.name), getattr(part, f.name))
                                         for f in fields(CableStatics) if f.name != "catenary"})


def soft_min(x: np.ndarray, width: float) -> np.ndarray:
    """Smooth lower bound of the minimum over the last axis, ``-w log sum exp(-x/w)`` (below the
    true minimum by at most ``w log n``, ``w log 6`` for six cables); NaN where any entry is
    NaN."""
    m = np.min(x, axis=-1, keepdims=True)
    return m[..., 0] - width * np.log(np.sum(np.exp(-(x - m) / width), axis=-1))
