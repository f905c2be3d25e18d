"""Pose distribution: how the feed's tilt is shared between the cabin (the cable robot's moving
plane, torsion 0) and the A-B rotator.

Two rules with one interface, ``cabin_rotation(p) -> R_C`` for feed positions ``p`` (N, 3), m:

- :class:`FractionRule` (``rule: fraction``): the cabin tilts by ``k`` x the feed's tilt about
  the same horizontal axis (:func:`.chain.cabin_rotation_fraction`).
- :class:`OptimalRule` (``rule: optimal``), after Yao et al. 2014 (Adv. Mech. Eng. 209167) and
  2018: the cabin orientation that keeps the six cabin-end catenary tensions
  (:func:`.statics.catenary_statics`) furthest inside the working range ``[T_min, T_max]``.

Criterion of ``optimal``. At each feed position we maximise, over the cabin's horizontal rotation
vector (tilt about the feed's tilt axis *and* about the radial axis, torsion 0), the soft minimum

    F = -w log sum_k exp(-m_k / w),   m = {T_i - T_min, T_max - T_i : i = 1..6},

of the twelve margins to the working range (``w`` = ``width``, 20 kN by default; F lies below
the smallest margin by at most ``w log 12``). Yao et al. minimise the A-B angle subject to the
tensions staying controllable; with the catenary model and FAST's 80 kN floor that constrained
optimum runs along the floor, switches between active cables with kinks in the pose (a hard
max-min has the same kinks where the slackest cable changes), and leaves no margin. The soft
minimum is smooth in the pose, and its optimum is smooth in the feed position: the width
rounds off the switches of the slackest cable over a few degrees of feed position. 20 kN gives
the same worst-case tension over the cap as 5 or 10 kN (about 139 kN on the grid optimum) and a
field twice as easy to fit. With the default geometry and the cabin held below 15 deg the
optimum tilts the cabin by 0-14.9 deg (its tilt axis turned by up to 0.6 deg from the feed's)
and leaves the A-B rotator 0-26.9 deg over the 40 deg cap, close to FAST's 0-14 and 0-26.4 deg;
the smallest cabin-end tension stays above about 138 kN, against 102 kN for ``fraction`` with
k = 0.35 (``scripts/pose_curve.py`` prints the curve).

Representation. The optimum is solved on a Cartesian grid of the feed's ``(x, y)`` over the
focal cap (tilt and azimuth are singular at the zenith), on the focal surface and on two
spheres about it (12 m above, 8 m below: the radial switch lines from start and park points),
and fitted by least squares as

    rv(p) = g(u, v, w) (z x s) + h(u, v, w) (s_x, s_y, 0),     R_C = exp([rv]x),
    (u, v) = -(s_x, s_y) / sin(za_fit),   w = (|p| - r_mid) / r_half,   s = -p / |p|,

with ``g`` and ``h`` sums of Chebyshev products ``T_i(u) T_j(v) T_k(w)``, ``i + j <= degree``
and ``k`` up to the number of radial layers less one. Both vector fields vanish at the zenith
and are polynomial in ``s``, so ``rv`` (and ``R_C``) is smooth everywhere including the zenith;
``g`` alone is the tilt about the feed's own axis (``g = k theta / sin theta`` is the fraction
rule), ``h`` turns the cabin's tilt axis away from the feed's. On the focal surface ``(u, v)``
is the feed's ``(x, y)`` over ``r sin(za_fit)``; the fit extends ``margin`` beyond the
workspace so that derivative stencils at the edge stay on fitted ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial.chebyshev import chebvander

from ..errors import InfeasibleError
from .chain import Geometry, cabin_rotation_fraction, feed_axis, inverse
from .rotations import rotation_from_vector
from .catenary import Catenary
from .statics import G_STANDARD, MassModel, Rope, catenary_statics, soft_min


# Room left below the cabin's tilt range by the optimum the fit is made to (rad): the fit
# smooths the bend where the limit starts to bind and may overshoot it by a little.
TILT_HEADROOM = np.deg2rad(0.2)


def _horizontal_frame(s: np.ndarray):
    """Unit horizontal axes ``n = (z x s)/|z x s|`` (about which z tilts onto s) and
    ``m = z x n``; at the zenith, where n is undefined, the site's x and y axes."""
    n = np.stack([-s[:, 1], s[:, 0], np.zeros(s.shape[0])], axis=-1)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    level = norm[:, 0] < 1e-12
    n = np.where(level[:, None], [[1.0, 0.0, 0.0]], n / np.where(level, 1.0, norm[:, 0])[:, None])
    m = np.stack([-n[:, 1], n[:, 0], np.zeros(s.shape[0])], axis=-1)
    return n, m


def _exponents(degree: int) -> np.ndarray:
    return np.array([(i, k - i) for k in range(degree + 1) for i in range(k + 1)], dtype=int)


def _basis(u: np.ndarray, v: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    d = int(exponents.max())
    return chebvander(u, d)[:, exponents[:, 0]] * chebvander(v, d)[:, exponents[:, 1]]


@dataclass(frozen=True)
class FractionRule:
    """``rule: fraction``: cabin tilt = ``k`` x the pointing's tilt (its zenith angle) about
    the same horizontal axis, whatever the feed's orientation (back-illumination leaves the
    difference to the A-B rotator)."""

    k: float

    name = "fraction"

    def rotation_vector(self, p: np.ndarray) -> np.ndarray:
        """Cabin rotation vector (N, 3), rad (horizontal: torsion 0)."""
        s = feed_axis(np.atleast_2d(np.asarray(p, float)))
        zxs = np.stack([-s[:, 1], s[:, 0], np.zeros(s.shape[0])], axis=-1)
        sin_t = np.linalg.norm(zxs, axis=-1)
        theta = np.arctan2(sin_t, s[:, 2])
        small = sin_t < 1e-6
        ratio = np.where(small, 1.0 + theta**2 / 6.0, theta / np.where(small, 1.0, sin_t))
        return self.k * ratio[:, None] * zxs

    def cabin_rotation(self, p: np.ndarray) -> np.ndarray:
        """``R_C`` (N, 3, 3) for feed positions ``p`` (N, 3), m."""
        return cabin_rotation_fraction(feed_axis(np.atleast_2d(np.asarray(p, float))), self.k)


@dataclass(frozen=True, eq=False)
class OptimalRule:
    """``rule: optimal``: the fitted tension-optimal cabin orientation (module docstring).

    Pure data: the Chebyshev coefficients of ``g`` and ``h`` and the fit's domain. Evaluation
    costs a few microseconds a sample (two small matrix products and Rodrigues' formula).
    """

    exponents: np.ndarray   # (M, 2) int: basis term k is T_i(u) T_j(v), (i, j) = exponents[k]
    g_coef: np.ndarray      # (R, M) tilt towards the feed, rad per unit |z x s|; row j: T_j(w)
    h_coef: np.ndarray      # (R, M) tilt about the radial axis, rad per unit |z x s|
    sin_fit_za: float       # sin of the zenith angle at which (u, v) reaches the unit circle
    radial_mid: float       # w = (|p| - radial_mid) / radial_half spans the fitted shell, m
    radial_half: float      # m
    max_za: float           # workspace zenith angle the rule was built for, rad
    width: float            # soft-min width used in the criterion, N
    fit_error: float        # largest |rv_fit - rv_optimum| over the build grid, rad

    name = "optimal"

    def tilt_functions(self, p: np.ndarray):
        """``(g, h)`` (N,) at feed positions ``p`` (N, 3): rad per unit ``|z x s|``."""
        p = np.atleast_2d(np.asarray(p, float))
        s = feed_axis(p)
        B = _basis(-s[:, 0] / self.sin_fit_za, -s[:, 1] / self.sin_fit_za, self.exponents)
        w = (np.linalg.norm(p, axis=-1) - self.radial_mid) / self.radial_half
        P = chebvander(w, self.g_coef.shape[0] - 1)
        return np.sum((B @ self.g_coef.T) * P, axis=-1), np.sum((B @ self.h_coef.T) * P, axis=-1)

    def rotation_vector(self, p: np.ndarray) -> np.ndarray:
        """Cabin rotation vector (N, 3), rad (horizontal: torsion 0)."""
        p = np.atleast_2d(np.asarray(p, float))
        s = feed_axis(p)
        g, h = self.tilt_functions(p)
        return np.stack([-g * s[:, 1] + h * s[:, 0], g * s[:, 0] + h * s[:, 1],
                         np.zeros(s.shape[0])], axis=-1)

    def cabin_rotation(self, p: np.ndarray) -> np.ndarray:
        """``R_C`` (N, 3, 3) for feed positions ``p`` (N, 3), m. Smooth (polynomial in the feed
        axis); beyond ``fit_za`` the polynomials extrapolate."""
        return rotation_from_vector(self.rotation_vector(p))

    @property
    def fit_za(self) -> float:
        """Zenith angle (rad) to which the fit grid extends."""
        return float(np.arcsin(self.sin_fit_za))

    def to_dict(self) -> dict:
        """Plain JSON-able form (for caching the built rule beside its config)."""
        return {"exponents": self.exponents.tolist(), "g_coef": self.g_coef.tolist(),
                "h_coef": self.h_coef.tolist(), "sin_fit_za": self.sin_fit_za,
                "radial_mid": self.radial_mid, "radial_half": self.radial_half,
                "max_za": self.max_za, "width": self.width, "fit_error": self.fit_error}

    @staticmethod
    def from_dict(d: dict) -> "OptimalRule":
        return OptimalRule(exponents=np.asarray(d["exponents"], dtype=int),
                           g_coef=np.asarray(d["g_coef"], float),
                           h_coef=np.asarray(d["h_coef"], float),
                           sin_fit_za=float(d["sin_fit_za"]),
                           radial_mid=float(d["radial_mid"]),
                           radial_half=float(d["radial_half"]), max_za=float(d["max_za"]),
                           width=float(d["width"]), fit_error=float(d["fit_error"]))


@dataclass(frozen=True)
class PoseTensions:
    """Cabin poses and their catenary statics for N feed positions (SI units)."""

    rotation_vector: np.ndarray   # (N, 3) cabin rotation vector, rad
    cabin_tension: np.ndarray     # (N, 6) N, cabin end (NaN where the balance fails)
    score: np.ndarray             # (N,) soft-min of the margins to [T_min, T_max], N


@dataclass(frozen=True)
class TensionModel:
    """Everything the criterion needs besides the pose (SI units): the margins are
    ``T_i - T_min`` and ``T_max - T_i`` for the six cables, their soft-min of ``width``."""

    geometry: Geometry
    masses: MassModel            # what the cables carry (its centre of mass moves with R_AB)
    rope: Rope
    tension_min: float           # N
    tension_max: float           # N
    width: float = 20.0e3        # soft-min width, N
    g: float = G_STANDARD        # m/s^2

    def statics(self, p: np.ndarray, rv: np.ndarray, initial: Catenary | None = None):
        """Catenary statics (:class:`.statics.CableStatics`, NaN where the balance fails) at
        feed positions ``p`` (N, 3), m, with cabin rotation vectors ``rv`` (N, 3), rad;
        ``initial``: ropes of nearby poses to start Newton from."""
        pose = inverse(p, self.geometry, rotation_from_vector(rv))
        com = self.masses.center_of_mass(pose.cabin_center, pose.cabin_rotation,
                                         pose.ab_rotation)
        return catenary_statics(pose.anchor_points, self.geometry.towers, com, self.masses.total,
                                self.rope, self.g, initial=initial, strict=False)

    def tensions(self, p: np.ndarray, rv: np.ndarray) -> np.ndarray:
        """Cabin-end catenary tensions (N, 6), N, at feed positions ``p`` (N, 3), m, with cabin
        rotation vectors ``rv`` (N, 3), rad; NaN where the balance fails."""
        return self.statics(p, rv).cabin_tension

    def score(self, T: np.ndarray) -> np.ndarray:
        """Soft-min (N) of the margins of tensions ``T`` (N, 6), N, to the working range; -inf
        where the balance failed."""
        f = soft_min(np.concatenate([T - self.tension_min, self.tension_max - T], axis=-1),
                     self.width)
        return np.where(np.isnan(f), -np.inf, f)

    def evaluate(self, p: np.ndarray, rv: np.ndarray) -> PoseTensions:
        """Tensions and score at feed positions ``p`` with cabin rotation vectors ``rv``."""
        T = self.tensions(p, rv)
        return PoseTensions(rotation_vector=rv, cabin_tension=T, score=self.score(T))


def optimal_rotation_vectors(p: np.ndarray, model: TensionModel, max_iter: int = 60,
                             step: float = np.deg2rad(0.2), tol: float = np.deg2rad(1e-4),
                             max_tilt: float = np.inf) -> PoseTensions:
    """The criterion's optimum at each feed position ``p`` (N, 3), m: a trust-region Newton
    ascent in the cabin's two tilt angles (about ``n = z x s`` and about ``z x n``), all
    positions at once.

    Start: the best of the fractions 0, 0.05, ..., 0.6 of the feed tilt. Each iteration takes the
    gradient and Hessian of the score by differences of ``step`` (rad) and moves to the Newton
    point within a trust radius (1 deg at first), or along the gradient where the Hessian is not
    negative definite; a step that does not raise the score is refused and the radius
    quartered. Steps are projected onto the disk ``tilt <= max_tilt`` (rad). A position is done
    when its trust radius falls below ``tol`` (rad) or after an accepted step shorter than
    ``tol``; at most ``max_iter`` iterations. Deterministic.
    """
    p = np.atleast_2d(np.asarray(p, float))
    npos = p.shape[0]
    s = feed_axis(p)
    n_ax, m_ax = _horizontal_frame(s)
    theta = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])

    ropes = None   # (H, V, L0) (N, 6) of each position's current pose, to warm-start Newton

    def score_at(idx, a, b, keep=False):
        k = a.shape[1]
        rv = a[..., None] * n_ax[idx, None, :] + b[..., None] * m_ax[idx, None, :]
        initial = None
        if ropes is not None:
            H, V, L0 = (np.repeat(x[idx], k, axis=0) for x in ropes)
            if np.all(np.isfinite(H)):
                w = model.rope.mass_per_length * model.g
                initial = Catenary(H, V, L0, np.full_like(H, w),
                                   np.full_like(H, model.rope.stiffness),
                                   np.zeros(H.shape, dtype=int))
        res = model.statics(np.repeat(p[idx], k, axis=0), rv.reshape(-1, 3), initial)
        f = model.score(res.cabin_tension).reshape(a.shape)
        if keep:
            return f, res
        return f

    everyone = np.arange(npos)
    fractions = np.linspace(0.0, 0.6, 13)
    start = score_at(everyone, theta[:, None] * fractions, np.zeros((npos, fractions.size)))
    a = np.minimum(theta * fractions[np.argmax(start, axis=-1)], max_tilt)
    b = np.zeros(npos)
    f0, res = score_at(everyone, a[:, None], b[:, None], keep=True)
    f0 = f0[:, 0]
    ropes = (res.horizontal_force, res.vertical_force, res.unstrained_length)
    radius = np.full(npos, np.deg2rad(1.0))
    active = np.ones(npos, dtype=bool)
    d = step
    da_k = np.array([d, -d, 0.0, 0.0, d])
    db_k = np.array([0.0, 0.0, d, -d, d])
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        ai, bi, fi, ri = a[idx], b[idx], f0[idx], radius[idx]
        fs = score_at(idx, ai[:, None] + da_k, bi[:, None] + db_k)
        # A pose without an equilibrium scores -inf: its differences are inf or NaN, which
        # the Newton test and nan_to_num below turn into no step (NaN) or a step of the
        # trust radius away from it (inf); numpy's warnings about them are no news.
        with np.errstate(invalid="ignore", over="ignore"):
            ga = (fs[:, 0] - fs[:, 1]) / (2 * d)
            gb = (fs[:, 2] - fs[:, 3]) / (2 * d)
            haa = (fs[:, 0] - 2 * fi + fs[:, 1]) / d**2
            hbb = (fs[:, 2] - 2 * fi + fs[:, 3]) / d**2
            hab = (fs[:, 4] - fs[:, 0] - fs[:, 2] + fi) / d**2
            det = haa * hbb - hab * hab
            newton = (haa < 0) & (det > 0) & np.isfinite(det)
            safe = np.where(newton, det, 1.0)
            sa = np.nan_to_num(np.where(newton, -(hbb * ga - hab * gb) / safe, ga))
            sb = np.nan_to_num(np.where(newton, -(haa * gb - hab * ga) / safe, gb))
            length = np.hypot(sa, sb)
        reach = ri / np.maximum(length, 1e-300)
        scale = np.where(length > 0, np.where(newton, np.minimum(1.0, reach), reach), 0.0)
        ca, cb = ai + scale * sa, bi + scale * sb
        over = np.maximum(np.hypot(ca, cb) / max_tilt, 1.0)
        ca, cb = ca / over, cb / over
        fc, res = score_at(idx, ca[:, None], cb[:, None], keep=True)
        fc = fc[:, 0]
        better = fc > fi
        for mine, new in zip(ropes, (res.horizontal_force, res.vertical_force,
                                     res.unstrained_length)):
            mine[idx] = np.where(better[:, None], new, mine[idx])
        moved = np.hypot(ca - ai, cb - bi)
        a[idx] = np.where(better, ca, ai)
        b[idx] = np.where(better, cb, bi)
        f0[idx] = np.where(better, fc, fi)
        radius[idx] = np.minimum(np.where(better, np.maximum(ri, 2.0 * moved), 0.25 * ri),
                                 np.deg2rad(2.0))
        active[idx] = (radius[idx] >= tol) & ~(better & (moved < tol))
    rv = a[:, None] * n_ax + b[:, None] * m_ax
    return model.evaluate(p, rv)


def cap_grid(n: int, fit_za: float):
    """Cartesian grid of ``n`` x ``n`` points of ``(u, v)`` in [-1, 1]^2 kept inside the unit
    disk, and the feed axes ``s`` (N, 3) there: ``(s_x, s_y) = -sin(fit_za) (u, v)``."""
    t = np.linspace(-1.0, 1.0, n)
    u, v = (x.ravel() for x in np.meshgrid(t, t, indexing="ij"))
    keep = u * u + v * v <= 1.0 + 1e-12
    u, v = u[keep], v[keep]
    sx, sy = -np.sin(fit_za) * u, -np.sin(fit_za) * v
    return u, v, np.stack([sx, sy, np.sqrt(1.0 - sx * sx - sy * sy)], axis=-1)


def fit_rule(p: np.ndarray, rv: np.ndarray, degree: int, sin_fit_za: float, radial_mid: float,
             radial_half: float, radial_degree: int, max_za: float,
             width: float) -> OptimalRule:
    """Least-squares fit of ``rv = g (z x s) + h (s_x, s_y, 0)`` to rotation vectors ``rv``
    (N, 3) at feed positions ``p`` (N, 3), m, with ``g`` and ``h`` polynomials of total
    ``degree`` in ``(u, v)`` times Chebyshev polynomials up to ``radial_degree`` in
    ``w = (|p| - radial_mid) / radial_half``; returns the :class:`OptimalRule`."""
    s = feed_axis(p)
    exps = _exponents(degree)
    B = _basis(-s[:, 0] / sin_fit_za, -s[:, 1] / sin_fit_za, exps)
    P = chebvander((np.linalg.norm(p, axis=-1) - radial_mid) / radial_half, radial_degree)
    BP = (P[:, :, None] * B[:, None, :]).reshape(B.shape[0], -1)
    # rv_x = -s_y g + s_x h, rv_y = s_x g + s_y h: one linear system in (g, h) coefficients.
    A = np.block([[-s[:, 1:2] * BP, s[:, 0:1] * BP], [s[:, 0:1] * BP, s[:, 1:2] * BP]])
    y = np.concatenate([rv[:, 0], rv[:, 1]])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    k = BP.shape[1]
    resid = (A @ coef - y).reshape(2, -1)
    shape = (radial_degree + 1, exps.shape[0])
    return OptimalRule(exponents=exps, g_coef=coef[:k].reshape(shape),
                       h_coef=coef[k:].reshape(shape), sin_fit_za=float(sin_fit_za),
                       radial_mid=float(radial_mid), radial_half=float(radial_half),
                       max_za=float(max_za), width=float(width),
                       fit_error=float(np.max(np.hypot(resid[0], resid[1]))))


def build_optimal_rule(geometry: Geometry, masses: MassModel, rope: Rope,
                       tension_min: float, tension_max: float, radius: float = 162.15,
                       max_za: float = np.deg2rad(40.0), grid: int = 25, degree: int = 8,
                       width: float = 20.0e3, max_tilt: float | None = None,
                       radial_offsets=(-12.0, 0.0, 8.0), margin: float = np.deg2rad(2.0),
                       g: float = G_STANDARD, check_tensions: bool = True) -> OptimalRule:
    """Build ``rule: optimal`` for a cable robot (module docstring): solve the criterion on a
    ``grid`` x ``grid`` Cartesian grid of the feed's ``(x, y)`` over the cap out to
    ``max_za + margin`` (rad), on the focal surface of ``radius`` (m) and on spheres
    ``radial_offsets`` (m, negative above it) about it, and fit polynomials of total ``degree``
    in ``(x, y)`` and of degree ``len(radial_offsets) - 1`` in the radius.

    The radial layers are there for the straight switch lines off the surface (from a start
    position or a park point), which run radially: 10 m above the surface the optimum tilts the
    cabin about 2 deg less than on it, and the surface's tilts there would cost 100 kN of the
    slackest tension. Between and beyond the layers the rule interpolates and extrapolates.

    ``masses`` describes everything the cables carry (its centre of mass moves with the A-B
    angles); ``rope`` the cables; ``tension_min``, ``tension_max`` (N) the working range; ``width``
    (N) the soft-min width; ``g`` (m/s^2) gravity; ``max_tilt`` (rad, optional) the cabin's
    tilt range: the optimum is sought with the tilt at most ``max_tilt - TILT_HEADROOM``, and the
    fitted rule is checked against ``max_tilt``. (A tilt margin inside the soft-min instead
    bends the whole field near the limit and fits worse.) Deterministic; a few seconds.

    Raises :class:`InfeasibleError` if the balance fails at a grid point for every tilt tried,
    or if, over the workspace part of the grid, the fitted rule puts a cable outside the working
    range on the focal surface (unless ``check_tensions`` is false: the config's
    ``tension_check: warn``, whose plans record the tensions outside the range instead) or the
    cabin beyond ``max_tilt``.
    """
    model = TensionModel(geometry, masses, rope,
                         float(tension_min), float(tension_max), float(width), float(g))
    fit_za = float(max_za + margin)
    _, _, s = cap_grid(grid, fit_za)
    offsets = np.asarray(radial_offsets, float)
    radii = np.repeat(radius + offsets, s.shape[0])
    p = -radii[:, None] * np.tile(s, (offsets.size, 1))
    cap = np.inf if max_tilt is None else max_tilt - TILT_HEADROOM
    best = optimal_rotation_vectors(p, model, max_tilt=cap)
    ok = np.isfinite(best.score)
    if not ok.all():
        within = "" if max_tilt is None else (
            f" within {np.rad2deg(cap):g} deg (the cabin's tilt range of "
            f"{np.rad2deg(max_tilt):g} deg less {np.rad2deg(TILT_HEADROOM):g} deg of headroom)")
        advice = ("raise cabin.max_tilt, or check the cable robot's geometry and mass"
                  if max_tilt is not None else
                  "check the cable robot's geometry and mass, or the radial offsets")
        raise InfeasibleError(
            f"pose rule 'optimal': no cabin tilt{within} balances the cabin with healthy "
            f"cables at {int((~ok).sum())} of {ok.size} grid points out to "
            f"{np.rad2deg(fit_za):.1f} deg and {offsets.min():+g} to {offsets.max():+g} m off "
            f"the focal surface; {advice}", mechanism="cables",
            quantity="catenary equilibrium")
    lo, hi = radius + offsets.min(), radius + offsets.max()
    rule = fit_rule(p, best.rotation_vector, degree, np.sin(fit_za), 0.5 * (lo + hi),
                    max(0.5 * (hi - lo), 1.0), offsets.size - 1, max_za, width)
    za = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])
    p_work = -radius * s[za <= max_za + 1e-12]
    T = model.tensions(p_work, rule.rotation_vector(p_work))
    if check_tensions and (not np.all(np.isfinite(T)) or T.min() < tension_min
                           or T.max() > tension_max):
        bad = float(np.nanmin(T)) if not np.all(T >= tension_min) else float(np.nanmax(T))
        raise InfeasibleError(
            f"pose rule 'optimal': the fitted cabin orientation leaves a cable tension of "
            f"{bad / 1e3:.1f} kN, outside the working range [{tension_min / 1e3:.0f}, "
            f"{tension_max / 1e3:.0f}] kN; raise the fit degree or grid, or widen the range",
            mechanism="cables", quantity="cable tension", value=bad,
            limit=float(tension_min if bad < tension_min else tension_max))
    if max_tilt is not None:
        # The tilt is cheap to evaluate: check it on a grid four times finer than the build's,
        # over the whole radial shell.
        _, _, fine = cap_grid(4 * grid, max_za)
        tilt = max(float(np.max(np.linalg.norm(rule.rotation_vector(-r * fine), axis=-1)))
                   for r in (lo, radius, hi))
        if tilt > max_tilt:
            raise InfeasibleError(
                f"pose rule 'optimal': the fitted cabin tilt reaches {np.rad2deg(tilt):.2f} "
                f"deg, beyond the cabin's {np.rad2deg(max_tilt):.2f} deg; raise the fit degree "
                "or cabin.max_tilt", mechanism="cabin", quantity="tilt", value=tilt,
                limit=float(max_tilt))
    return rule
