"""One table of every limit a plan is held to: mechanism, quantity, limit (SI), display unit
and the config key it comes from, with how the value scales when a motion is stretched in time.

Built once per config (``Config.limit_table``). The duration searches (``plan/stages.py``
``mechanism_peak``: the rows of the mechanisms the feed's pose drives), the observations' own
check (``stages.check_observation``) and the check of the written output (``plan/checks.py``)
all read it, so what a search stretches for is what the output is checked against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEG = 180.0 / math.pi   # rad -> deg, the display scale of angles

FEED_QUANTITIES = (("speed", "mm/s"), ("acceleration", "mm/s^2"), ("jerk", "mm/s^3"))
ANGLE_QUANTITIES = (("angle", "deg", 0), ("rate", "deg/s", 1), ("acceleration", "deg/s^2", 2),
                    ("jerk", "deg/s^3", 3))
AB_AXES = ("A-B rotator axis A", "A-B rotator axis B")


@dataclass(frozen=True)
class Limit:
    """One row of the table.

    ``power``: how the value scales when a motion is stretched to a longer duration T, as
    (1/T)^power (1 rates, 2 accelerations, 3 jerks); 0 for a range or bound that no stretch
    changes. ``derived``: a mechanism the feed's pose drives through the inverse kinematics
    (cabin, A-B rotator, winches), which the duration searches stretch a motion for; the feed
    and the multibeam are planned within their own limits directly. ``per_rope``: one value
    per rope, (N, 6), NaN where the ropes have no equilibrium (the tension rows report that).
    ``below``: a lower bound. ``feed_set``: for the feed, the segment kinds' limit set.
    """

    mechanism: str
    quantity: str
    limit: float
    unit: str
    scale: float          # SI -> unit
    source: str           # the config key
    power: int = 0
    derived: bool = False
    per_rope: bool = False
    below: bool = False
    feed_set: str | None = None

    @property
    def key(self) -> tuple[str, str]:
        return self.mechanism, self.quantity


@dataclass(frozen=True)
class LimitTable:
    """Every limit of a config, one :class:`Limit` row each."""

    rows: tuple[Limit, ...]

    def __iter__(self):
        return iter(self.rows)

    def derived(self) -> tuple[Limit, ...]:
        return tuple(r for r in self.rows if r.derived)

    def feed(self, feed_set: str) -> tuple[Limit, ...]:
        """The feed's speed, acceleration and jerk limits of one set (observe, switch, ...)."""
        return tuple(r for r in self.rows if r.feed_set == feed_set)

    def row(self, mechanism: str, quantity: str) -> Limit:
        return next(r for r in self.rows if r.key == (mechanism, quantity))


def _rotary(mechanism: str, key: str, lim, range_key: str, derived: bool) -> list[Limit]:
    values = (lim.range, lim.limits.speed, lim.limits.acceleration, lim.limits.jerk)
    keys = (range_key, "rate", "acceleration", "jerk")
    return [Limit(mechanism, q, values[k], unit, DEG, f"{key}.{keys[k]}", power=k,
                  derived=derived) for q, unit, k in ANGLE_QUANTITIES]


def build(*, feed_limits: dict, max_zenith_angle: float, cabin, ab_rotator, multibeam, winch,
          tension_min: float, tension_max: float) -> LimitTable:
    """The table of a config's limits (input/config.py's parts), in the order the output check
    reports them."""
    rows = []
    for k, (q, unit) in enumerate(FEED_QUANTITIES):
        for name, lim in feed_limits.items():
            rows.append(Limit("feed", q, (lim.speed, lim.acceleration, lim.jerk)[k], unit, 1e3,
                              f"feed_limits.{name}.{q}", power=k + 1, feed_set=name))
    rows.append(Limit("feed", "zenith angle", max_zenith_angle, "deg", DEG,
                      "reflector.max_zenith_angle"))
    c = cabin.limits
    rows += [Limit("cabin", "tilt", cabin.range, "deg", DEG, "cabin.max_tilt", derived=True),
             Limit("cabin", "angular rate", c.speed, "deg/s", DEG, "cabin.rate", power=1,
                   derived=True),
             Limit("cabin", "angular acceleration", c.acceleration, "deg/s^2", DEG,
                   "cabin.acceleration", power=2, derived=True),
             Limit("cabin", "angular jerk", c.jerk, "deg/s^3", DEG, "cabin.jerk", power=3,
                   derived=True)]
    for name in AB_AXES:
        rows += _rotary(name, "ab_rotator", ab_rotator, "range", True)
    rows += _rotary("multibeam", "multibeam", multibeam, "range", False)
    rows += [Limit("winch", "payout rate", winch.payout_rate, "m/s", 1.0, "winch.payout_rate",
                   power=1, derived=True, per_rope=True),
             Limit("winch", "payout acceleration", winch.payout_acceleration, "m/s^2", 1.0,
                   "winch.payout_acceleration", power=2, derived=True, per_rope=True),
             Limit("winch", "tension rate", winch.tension_rate, "kN/s", 1e-3,
                   "winch.tension_rate", power=1, derived=True, per_rope=True),
             Limit("winch", "power", winch.power, "kW", 1e-3, "winch.power", power=1,
                   derived=True, per_rope=True)]
    rows += [Limit("cable robot", "smallest cable tension", tension_min, "kN", 1e-3,
                   "cable_robot.tension_min", below=True),
             Limit("cable robot", "largest cable tension", tension_max, "kN", 1e-3,
                   "cable_robot.tension_max")]
    return LimitTable(tuple(rows))


def values(cabin_omega, cabin_tilt, ab, rope_rates, multibeam=None) -> dict:
    """The sampled value of each row (by :attr:`Limit.key`) of the mechanisms that have one
    array per quantity: from mechanism states and rope rates (searches) or setpoints
    (the output check). ``cabin_omega`` (N, 3), ``cabin_tilt`` (N,), ``ab`` (4, N, 2),
    ``rope_rates`` a statics.RopeRates, ``multibeam`` (4, N) or None."""
    out = {("cabin", "tilt"): cabin_tilt,
           ("cabin", "angular rate"): cabin_omega[:, 0],
           ("cabin", "angular acceleration"): cabin_omega[:, 1],
           ("cabin", "angular jerk"): cabin_omega[:, 2]}
    for axis, name in enumerate(AB_AXES):
        for q, _, k in ANGLE_QUANTITIES:
            out[(name, q)] = ab[k, :, axis]
    if multibeam is not None:
        for q, _, k in ANGLE_QUANTITIES:
            out[("multibeam", q)] = multibeam[k]
    r = rope_rates
    out.update({("winch", "payout rate"): r.payout_rate,
                ("winch", "payout acceleration"): r.payout_accel,
                ("winch", "tension rate"): r.tower_tension_rate,
                ("winch", "power"): r.winch_power})
    return out
