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
focal cap (tilt and azimuth are singular at the zenith) and fitted by least squares as

    rv(s) = g(u, v) (z x s) + h(u, v) (s_x, s_y, 0),     R_C = exp([rv]x),
    (u, v) = -(s_x, s_y) / sin(za_fit),                 (the feed's x, y over r sin(za_fit))

with ``g`` and ``h`` polynomials of total degree ``degree`` in products of Chebyshev
polynomials ``T_i(u) T_j(v)``. Both vector fields vanish at the zenith and are polynomial in
``s``, so ``rv`` (and ``R_C``) is smooth everywhere including the zenith; ``g`` alone is the
tilt about the feed's own axis (``g = k theta / sin theta`` is the fraction rule), ``h`` turns the
cabin's tilt axis away from the feed's. The feed axis is ``s = -p / |p|`` everywhere (see
docs/design.md), so the rule is a function of the direction only; the fit extends ``margin``
beyond the workspace so that derivative stencils at the edge stay on fitted ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InfeasibleError
from .chain import Geometry, cabin_rotation_fraction, feed_axis, inverse
from .rotations import rotation_from_vector
from .statics import G_STANDARD, Rope, catenary_statics, center_of_mass


# Room left below the cabin's tilt range by the optimum the fit is made to (rad): the fit
# smooths the bend where the limit starts to bind and may overshoot it by a little.
TILT_HEADROOM = np.deg2rad(0.2)


def soft_min(x: np.ndarray, width: float) -> np.ndarray:
    """Smooth lower bound of the minimum over the last axis, ``-w log sum exp(-x/w)`` (below the
    true minimum by at most ``w log n``); NaN where any entry is NaN."""
    m = np.min(x, axis=-1, keepdims=True)
    return m[..., 0] - width * np.log(np.sum(np.exp(-(x - m) / width), axis=-1))


def _horizontal_frame(s: np.ndarray):
    """Unit horizontal axes ``n = (z x s)/|z x s|`` (about which z tilts onto s) and
    ``m = z x n``; at the zenith, where n is undefined, the site's x and y axes."""
    n = np.stack([-s[:, 1], s[:, 0], np.zeros(s.shape[0])], axis=-1)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    level = norm[:, 0] < 1e-12
    n = np.where(level[:, None], [[1.0, 0.0, 0.0]], n / np.where(level, 1.0, norm[:, 0])[:, None])
    m = np.stack([-n[:, 1], n[:, 0], np.zeros(s.shape[0])], axis=-1)
    return n, m


def _chebyshev(x: np.ndarray, degree: int) -> np.ndarray:
    """``T_0(x) .. T_degree(x)``, shape ``x.shape + (degree + 1,)``."""
    out = [np.ones_like(x), x]
    for _ in range(2, degree + 1):
        out.append(2.0 * x * out[-1] - out[-2])
    return np.stack(out[:degree + 1], axis=-1)


def _exponents(degree: int) -> np.ndarray:
    return np.array([(i, k - i) for k in range(degree + 1) for i in range(k + 1)], dtype=int)


def _basis(u: np.ndarray, v: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    d = int(exponents.max())
    return _chebyshev(u, d)[:, exponents[:, 0]] * _chebyshev(v, d)[:, exponents[:, 1]]


@dataclass(frozen=True)
class FractionRule:
    """``rule: fraction``: cabin tilt = ``k`` x feed tilt about the same horizontal axis."""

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
    g_coef: np.ndarray      # (M,) tilt towards the feed, rad per unit |z x s|
    h_coef: np.ndarray      # (M,) tilt about the radial axis, rad per unit |z x s|
    sin_fit_za: float       # sin of the zenith angle at which (u, v) reaches the unit circle
    max_za: float           # workspace zenith angle the rule was built for, rad
    width: float            # soft-min width used in the criterion, N
    fit_error: float        # largest |rv_fit - rv_optimum| over the build grid, rad

    name = "optimal"

    def coordinates(self, s: np.ndarray):
        """Normalised fit coordinates ``(u, v)`` of feed axes ``s`` (N, 3)."""
        return -s[:, 0] / self.sin_fit_za, -s[:, 1] / self.sin_fit_za

    def tilt_functions(self, p: np.ndarray):
        """``(g, h)`` (N,) at feed positions ``p`` (N, 3): rad per unit ``|z x s|``."""
        s = feed_axis(np.atleast_2d(np.asarray(p, float)))
        b = _basis(*self.coordinates(s), self.exponents)
        return b @ self.g_coef, b @ self.h_coef

    def rotation_vector(self, p: np.ndarray) -> np.ndarray:
        """Cabin rotation vector (N, 3), rad (horizontal: torsion 0)."""
        s = feed_axis(np.atleast_2d(np.asarray(p, float)))
        b = _basis(*self.coordinates(s), self.exponents)
        g, h = b @ self.g_coef, b @ self.h_coef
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
                "max_za": self.max_za, "width": self.width, "fit_error": self.fit_error}

    @staticmethod
    def from_dict(d: dict) -> "OptimalRule":
        return OptimalRule(exponents=np.asarray(d["exponents"], dtype=int),
                           g_coef=np.asarray(d["g_coef"], float),
                           h_coef=np.asarray(d["h_coef"], float),
                           sin_fit_za=float(d["sin_fit_za"]), max_za=float(d["max_za"]),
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
    mass: float                  # kg
    com_offset: np.ndarray       # (3,) cabin frame, m
    rope: Rope
    tension_min: float           # N
    tension_max: float           # N
    width: float = 20.0e3        # soft-min width, N
    g: float = G_STANDARD        # m/s^2

    def tensions(self, p: np.ndarray, rv: np.ndarray) -> np.ndarray:
        """Cabin-end catenary tensions (N, 6), N, at feed positions ``p`` (N, 3), m, with cabin
        rotation vectors ``rv`` (N, 3), rad; NaN where the balance fails."""
        pose = inverse(p, self.geometry, rotation_from_vector(rv))
        com = center_of_mass(pose.cabin_center, pose.cabin_rotation, self.com_offset)
        res = catenary_statics(pose.anchor_points, self.geometry.towers, com, self.mass,
                               self.rope, self.g, strict=False)
        return res.cabin_tension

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

    def score_at(idx, a, b):
        k = a.shape[1]
        rv = a[..., None] * n_ax[idx, None, :] + b[..., None] * m_ax[idx, None, :]
        T = model.tensions(np.repeat(p[idx], k, axis=0), rv.reshape(-1, 3))
        return model.score(T).reshape(a.shape)

    everyone = np.arange(npos)
    fractions = np.linspace(0.0, 0.6, 13)
    start = score_at(everyone, theta[:, None] * fractions, np.zeros((npos, fractions.size)))
    a = np.minimum(theta * fractions[np.argmax(start, axis=-1)], max_tilt)
    b = np.zeros(npos)
    f0 = score_at(everyone, a[:, None], b[:, None])[:, 0]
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
        fc = score_at(idx, ca[:, None], cb[:, None])[:, 0]
        better = fc > fi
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


def fit_rule(s: np.ndarray, rv: np.ndarray, degree: int, sin_fit_za: float, max_za: float,
             width: float) -> OptimalRule:
    """Least-squares fit of ``rv = g (z x s) + h (s_x, s_y, 0)`` to rotation vectors ``rv``
    (N, 3) at feed axes ``s`` (N, 3); returns the :class:`OptimalRule`."""
    exps = _exponents(degree)
    B = _basis(-s[:, 0] / sin_fit_za, -s[:, 1] / sin_fit_za, exps)
    # rv_x = -s_y g + s_x h, rv_y = s_x g + s_y h: one linear system in (g, h) coefficients.
    A = np.block([[-s[:, 1:2] * B, s[:, 0:1] * B], [s[:, 0:1] * B, s[:, 1:2] * B]])
    y = np.concatenate([rv[:, 0], rv[:, 1]])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    m = exps.shape[0]
    resid = (A @ coef - y).reshape(2, -1)
    err = float(np.max(np.hypot(resid[0], resid[1])))
    return OptimalRule(exponents=exps, g_coef=coef[:m], h_coef=coef[m:],
                       sin_fit_za=float(sin_fit_za), max_za=float(max_za), width=float(width),
                       fit_error=err)


def build_optimal_rule(geometry: Geometry, mass: float, com_offset, rope: Rope,
                       tension_min: float, tension_max: float, radius: float = 162.15,
                       max_za: float = np.deg2rad(40.0), grid: int = 25, degree: int = 8,
                       width: float = 20.0e3, max_tilt: float | None = None,
                       margin: float = np.deg2rad(2.0), g: float = G_STANDARD) -> OptimalRule:
    """Build ``rule: optimal`` for a cable robot (module docstring): solve the criterion on a
    ``grid`` x ``grid`` Cartesian grid of the feed's ``(x, y)`` over the cap out to
    ``max_za + margin`` (rad) on the focal surface of ``radius`` (m), and fit polynomials of
    total ``degree``.

    ``mass`` (kg) and ``com_offset`` ((3,), cabin frame, m) describe everything the cables
    carry; ``rope`` the cables; ``tension_min``, ``tension_max`` (N) the working range; ``width``
    (N) the soft-min width; ``max_tilt`` (rad, optional) the cabin's tilt range: the optimum is
    sought with the tilt at most ``max_tilt - TILT_HEADROOM``, and the fitted rule is checked
    against ``max_tilt``. (A tilt margin inside the soft-min instead bends the whole field near
    the limit and fits worse.) At the defaults it takes 2-3 s; deterministic. Raises
    :class:`InfeasibleError` if the balance fails at a grid point for every tilt tried, or if
    the fitted rule puts a cable outside the working range or the cabin beyond ``max_tilt`` on
    the workspace part of the grid.
    """
    model = TensionModel(geometry, float(mass), np.asarray(com_offset, float), rope,
                         float(tension_min), float(tension_max), float(width), float(g))
    fit_za = float(max_za + margin)
    _, _, s = cap_grid(grid, fit_za)
    cap = np.inf if max_tilt is None else max_tilt - TILT_HEADROOM
    best = optimal_rotation_vectors(-radius * s, model, max_tilt=cap)
    ok = np.isfinite(best.score)
    if not ok.all():
        raise InfeasibleError(
            f"pose rule 'optimal': no cabin tilt balances the cabin with healthy cables at "
            f"{int((~ok).sum())} of {ok.size} grid points out to {np.rad2deg(fit_za):.1f} deg; "
            "check the cable robot's geometry and mass", mechanism="cables",
            quantity="catenary equilibrium")
    rule = fit_rule(s, best.rotation_vector, degree, np.sin(fit_za), max_za, width)
    za = np.arctan2(np.hypot(s[:, 0], s[:, 1]), s[:, 2])
    p = -radius * s[za <= max_za + 1e-12]
    rv = rule.rotation_vector(p)
    T = model.tensions(p, rv)
    if not np.all(np.isfinite(T)) or T.min() < tension_min or T.max() > tension_max:
        bad = float(np.nanmin(T)) if not np.all(T >= tension_min) else float(np.nanmax(T))
        raise InfeasibleError(
            f"pose rule 'optimal': the fitted cabin orientation leaves a cable tension of "
            f"{bad / 1e3:.1f} kN, outside the working range [{tension_min / 1e3:.0f}, "
            f"{tension_max / 1e3:.0f}] kN; raise the fit degree or grid, or widen the range",
            mechanism="cables", quantity="cable tension", value=bad,
            limit=float(tension_min if bad < tension_min else tension_max))
    if max_tilt is not None:
        # The tilt is cheap to evaluate: check it on a grid four times finer than the build's.
        _, _, fine = cap_grid(4 * grid, max_za)
        tilt = float(np.max(np.linalg.norm(rule.rotation_vector(-radius * fine), axis=-1)))
        if tilt > max_tilt:
            raise InfeasibleError(
                f"pose rule 'optimal': the fitted cabin tilt reaches {np.rad2deg(tilt):.2f} "
                f"deg, beyond the cabin's {np.rad2deg(max_tilt):.2f} deg; raise the fit degree "
                "or cabin.max_tilt", mechanism="cabin", quantity="tilt", value=tilt,
                limit=float(max_tilt))
    return rule
