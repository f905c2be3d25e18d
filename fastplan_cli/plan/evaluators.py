"""What a segment evaluates, as frozen values: the feed's state, the multibeam angle's and the
beam centre's sky position at integer-ns instants (``at(t_ns)``), so that a plan is data that
can be pickled, compared and printed.

Feed: :class:`Rest`, :class:`PathMove` (a profile along a switch line or focal arc),
:class:`TimeWarp` (a start or termination along the observation's own path),
:class:`SkyFeed` (an observation's fitted sky path), :class:`PlaneMove` (a transition in a
gnomonic plane). Multibeam: :class:`ConstantAngle`, :class:`AngleMove`, :class:`AnglePath`,
:class:`AngleWarp`. Sky: :class:`AlongLine`, :class:`FixedDirection`. Any of them later in time:
:func:`shifted`.

Each takes an int64 ns array (or anything ``np.asarray`` makes one of) and returns states for
every instant, float seconds inside measured from its own origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fastplan_cli import motion
from fastplan_cli.sky import astrometry as astro
from fastplan_cli.plan.timeline import AngleState, FeedState
from fastplan_cli.units import NS


def _ns(t_ns) -> np.ndarray:
    return np.asarray(t_ns, dtype=np.int64)


def _brief(value) -> str:
    if isinstance(value, np.ndarray):
        return f"array{value.shape}"
    if isinstance(value, float):
        return f"{value:.6g}"
    return type(value).__name__ if hasattr(value, "__dataclass_fields__") else repr(value)


class _Evaluator:
    """A frozen evaluator's short text: its kind and its fields, arrays and nested values by
    shape and type only."""

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={_brief(getattr(self, k))}"
                           for k in self.__dataclass_fields__)
        return f"{type(self).__name__}({fields})"


# --------------------------------------------------------------------------------------------
# Feed

@dataclass(frozen=True, eq=False, repr=False)
class Rest(_Evaluator):
    """At rest at ``position`` (m)."""

    position: np.ndarray

    def at(self, t_ns) -> FeedState:
        n = np.asarray(t_ns).size
        z = np.zeros((n, 3))
        return FeedState(np.tile(self.position, (n, 1)), z, z, z)


def along(path, profile: motion.Profile | None, duration_s: float, u) -> FeedState:
    """Feed state along ``path`` (stages.Line or GreatCircle) at ``u`` s into the path profile
    ``profile`` (None: at the path's start, at rest), held at its end after ``duration_s``."""
    if profile is None:
        z = np.zeros(np.size(u))
        return path.state(z, z, z, z)
    x = profile.at(np.clip(u, 0.0, duration_s))
    return path.state(np.clip(x.p, 0.0, path.length), x.v, x.a, x.j)


@dataclass(frozen=True, eq=False, repr=False)
class PathMove(_Evaluator):
    """A rest-to-rest move along ``path`` with the path profile ``profile`` (None: no motion)
    lasting ``duration_s`` s from ``t0_ns``."""

    path: object
    profile: motion.Profile | None
    duration_s: float
    t0_ns: int

    def at(self, t_ns) -> FeedState:
        return along(self.path, self.profile, self.duration_s, (_ns(t_ns) - self.t0_ns) / NS)


@dataclass(frozen=True, eq=False, repr=False)
class PathFeed(_Evaluator):
    """Feed state opposite a fitted direction path (sky/paths.py ChebyshevPath), as a function
    of float seconds from the path's origin: ``p = -r s(tau)`` and its derivatives, shape
    (4, N, 3)."""

    path: object
    radius: float

    def __call__(self, tau_s) -> np.ndarray:
        return -self.radius * self.path.evaluate_s(tau_s)[:, :, :3]


def warped(P, tau: motion.Samples) -> FeedState:
    """Feed state along a path P(tau) traversed with a time warp tau(t) (chain rule)."""
    D = P(tau.p)
    td, tdd, tddd = (x[:, None] for x in (tau.v, tau.a, tau.j))
    return FeedState(D[0], D[1] * td, D[2] * td**2 + D[1] * tdd,
                     D[3] * td**3 + 3 * D[2] * td * tdd + D[1] * tddd)


def tau_samples(profile: motion.Profile, u, edge_tau: float, is_start: bool) -> motion.Samples:
    """The warp's samples anchored at the observation's edge: tau = edge_tau at the end of a
    start, at the beginning of a termination (a shaped termination's profile starts at -c)."""
    x = profile.at(u)
    off = profile.end.p if is_start else profile.start.p
    return motion.Samples(x.t, edge_tau + x.p - off, x.v, x.a, x.j)


def _from_edge(t_ns, edge_ns: int, duration_s: float, is_start: bool) -> np.ndarray:
    """Seconds into a start (ending at ``edge_ns``) or termination (starting there), measured
    from the edge so that the edge itself is exact, within [0, duration_s]."""
    return np.clip((duration_s if is_start else 0.0) + (_ns(t_ns) - edge_ns) / NS, 0.0,
                   duration_s)


@dataclass(frozen=True, eq=False, repr=False)
class TimeWarp(_Evaluator):
    """A start (ending at ``edge_ns``) or termination (starting there) along the observation's
    own path ``path`` (a :class:`PathFeed`) with the warp profile ``profile``; ``edge_tau``: the
    path parameter (s) of the edge."""

    path: PathFeed
    profile: motion.Profile
    edge_ns: int
    edge_tau: float
    is_start: bool

    def at(self, t_ns) -> FeedState:
        u = _from_edge(t_ns, self.edge_ns, self.profile.duration, self.is_start)
        return warped(self.path, tau_samples(self.profile, u, self.edge_tau, self.is_start))


@dataclass(frozen=True, eq=False, repr=False)
class SkyFeed(_Evaluator):
    """The feed opposite a fitted direction path (ChebyshevPath of ns) on the focal surface of
    radius ``radius``."""

    path: object
    radius: float

    def at(self, t_ns) -> FeedState:
        v = self.path.evaluate(t_ns)[:, :, :3]
        r = self.radius
        return FeedState(-r * v[0], -r * v[1], -r * v[2], -r * v[3])


@dataclass(frozen=True, eq=False, repr=False)
class PlaneMove(_Evaluator):
    """A transition of two synchronised axes in a gnomonic plane (sky/scans.py Transition)
    started at ``t0_ns``."""

    transition: object
    t0_ns: int

    def at(self, t_ns) -> FeedState:
        return self.transition.state((_ns(t_ns) - self.t0_ns) / NS)


# --------------------------------------------------------------------------------------------
# Multibeam

@dataclass(frozen=True, eq=False, repr=False)
class ConstantAngle(_Evaluator):
    """The angle ``value`` (rad) at every instant."""

    value: float

    def at(self, t_ns) -> AngleState:
        return AngleState.constant(self.value, np.asarray(t_ns).size)


@dataclass(frozen=True, eq=False, repr=False)
class AngleMove(_Evaluator):
    """The angle of ``profile`` started at ``t0_ns``, held at its end."""

    profile: motion.Profile
    t0_ns: int

    def at(self, t_ns) -> AngleState:
        u = np.clip((_ns(t_ns) - self.t0_ns) / NS, 0.0, self.profile.duration)
        x = self.profile.at(u)
        return AngleState(x.p, x.v, x.a, x.j)


def angle_eval(profile: motion.Profile | None, value: float, t0_ns: int):
    """Multibeam angle from a profile started at ``t0_ns`` (held at its end), or constant."""
    return ConstantAngle(value) if profile is None else AngleMove(profile, t0_ns)


@dataclass(frozen=True, eq=False, repr=False)
class AnglePath(_Evaluator):
    """The angle of a fitted one-component path (ChebyshevPath of ns)."""

    path: object

    def at(self, t_ns) -> AngleState:
        v = self.path.evaluate(_ns(t_ns))[:, :, 0]
        return AngleState(v[0], v[1], v[2], v[3])


@dataclass(frozen=True, eq=False, repr=False)
class AngleWarp(_Evaluator):
    """The angle during a start (ending at ``edge_ns``) or termination (starting there) lasting
    ``duration_s``: ``profile`` offset by ``offset`` (rad)."""

    profile: motion.Profile
    edge_ns: int
    duration_s: float
    is_start: bool
    offset: float

    def at(self, t_ns) -> AngleState:
        x = self.profile.at(_from_edge(t_ns, self.edge_ns, self.duration_s, self.is_start))
        return AngleState(x.p + self.offset, x.v, x.a, x.j)


# --------------------------------------------------------------------------------------------
# Sky

@dataclass(frozen=True, eq=False, repr=False)
class AlongLine(_Evaluator):
    """The ICRS (ra, dec) of a sky line (sky/scans.py SkyLine)."""

    line: object

    def at(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        return self.line.radec(t_ns)


@dataclass(frozen=True, eq=False, repr=False)
class FixedDirection(_Evaluator):
    """The ICRS (ra, dec) that a fixed observed direction (az, zd) looks at over time."""

    az: float
    zd: float
    site: object
    eop: object
    atmosphere: object

    def at(self, t_ns) -> tuple[np.ndarray, np.ndarray]:
        t = _ns(t_ns)
        ra, dec = astro.observed_to_icrs(np.full(t.size, float(self.az)),
                                         np.full(t.size, float(self.zd)), t, self.site,
                                         self.eop, self.atmosphere)
        return np.asarray(ra, dtype=float).ravel(), np.asarray(dec, dtype=float).ravel()


# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, repr=False)
class Shifted(_Evaluator):
    """``inner`` ``dt_ns`` later: it sees the original times."""

    inner: object
    dt_ns: int

    def at(self, t_ns):
        return self.inner.at(_ns(t_ns) - self.dt_ns)


def shifted(evaluator, dt_ns: int):
    """``evaluator`` ``dt_ns`` later (one :class:`Shifted` however often it is shifted)."""
    if dt_ns == 0:
        return evaluator
    if isinstance(evaluator, Shifted):
        return shifted(evaluator.inner, evaluator.dt_ns + dt_ns)
    return Shifted(evaluator, dt_ns)
