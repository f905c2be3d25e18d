"""Quantities with units, as written in request and config files, converted to SI once.

A value states its unit (``"15 arcsec/s"``, ``"20 min"``); a bare number where a unit is needed
is an error that shows the expected form, never a guess. Inside fastplan everything is SI and
radians, except where a name says otherwise (``pressure_hpa``, ``temperature_c``). Time is
integer nanoseconds since the Unix epoch at the edges (:data:`NS`, :func:`utc`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from fractions import Fraction

_DEG = math.pi / 180.0

# kind -> (unit -> factor to SI), an example for messages, and the SI unit's name.
KINDS: dict[str, tuple[dict[str, float], str]] = {
    "angle": ({"rad": 1.0, "deg": _DEG, "arcmin": _DEG / 60, "arcsec": _DEG / 3600,
               "mas": _DEG / 3.6e6}, "20 arcmin"),
    "length": ({"m": 1.0, "mm": 1e-3, "cm": 1e-2, "km": 1e3}, "4.5 m"),
    "duration": ({"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0}, "20 min"),
    "frequency": ({"Hz": 1.0, "kHz": 1e3}, "10 Hz"),
    "speed": ({"m/s": 1.0, "mm/s": 1e-3, "km/s": 1e3}, "400 mm/s"),
    "acceleration": ({"m/s^2": 1.0, "mm/s^2": 1e-3}, "25 mm/s^2"),
    "jerk": ({"m/s^3": 1.0, "mm/s^3": 1e-3}, "5 mm/s^3"),
    "angular_rate": ({"rad/s": 1.0, "deg/s": _DEG, "deg/min": _DEG / 60, "deg/h": _DEG / 3600,
                      "arcmin/s": _DEG / 60, "arcsec/s": _DEG / 3600,
                      "mas/yr": _DEG / 3.6e6 / 31557600.0}, "15 arcsec/s"),
    "angular_acceleration": ({"rad/s^2": 1.0, "deg/s^2": _DEG, "arcsec/s^2": _DEG / 3600},
                             "0.02 deg/s^2"),
    "angular_jerk": ({"rad/s^3": 1.0, "deg/s^3": _DEG, "arcsec/s^3": _DEG / 3600},
                     "0.005 deg/s^3"),
    "pressure_hpa": ({"hPa": 1.0, "mbar": 1.0, "Pa": 0.01, "kPa": 10.0}, "888 hPa"),
    "temperature_c": ({"degC": 1.0}, "15 degC"),
    "mass": ({"kg": 1.0, "t": 1000.0}, "30091.8 kg"),
    "linear_density": ({"kg/m": 1.0}, "10 kg/m"),
    "force": ({"N": 1.0, "kN": 1e3, "MN": 1e6}, "120 kN"),
    "force_rate": ({"N/s": 1.0, "kN/s": 1e3}, "10 kN/s"),
    "power": ({"W": 1.0, "kW": 1e3, "MW": 1e6}, "200 kW"),
}

_ALIASES = {"m/s2": "m/s^2", "mm/s2": "mm/s^2", "m/s3": "m/s^3", "mm/s3": "mm/s^3",
            "deg/s2": "deg/s^2", "deg/s3": "deg/s^3", "rad/s2": "rad/s^2", "rad/s3": "rad/s^3",
            "sec": "s", "second": "s", "seconds": "s", "minute": "min", "minutes": "min",
            "hour": "h", "hours": "h", "degree": "deg", "degrees": "deg", "hz": "Hz",
            "°C": "degC", "C": "degC", "°": "deg"}

NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
# A duration as hours:minutes:seconds ("00:10:00", "1:30:00.5"); two parts ("20:00") would be
# ambiguous (minutes:seconds or hours:minutes) and are refused.
HMS_PATTERN = r"^ *([0-9]{1,6}):([0-5]?[0-9]):([0-5]?[0-9](?:\.[0-9]{0,9})?) *$"
_HMS = re.compile(HMS_PATTERN)
_QUANTITY = re.compile(rf"^\s*(?P<num>{NUMBER})\s*(?P<unit>[^\s\d+\-.][^\s]*)?\s*$",
                       re.ASCII)   # ASCII digits and spaces only, as the JSON Schema


class UnitError(ValueError):
    """A value that is not a quantity of the expected kind; the message says what to write."""


@dataclass(frozen=True)
class Quantity:
    """A parsed quantity: its SI value, the exact decimal number and the unit as written."""

    si: float
    number: Fraction
    unit: str
    factor: float


def unit_kind(unit: str) -> str | None:
    unit = _ALIASES.get(unit, unit)
    for kind, (table, _) in KINDS.items():
        if unit in table:
            return kind
    return None


def example(kind: str) -> str:
    return KINDS[kind][1]


def _readable(kind: str) -> str:
    return kind.removesuffix("_hpa").removesuffix("_c").replace("_", " ")


def _article(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def parse_quantity(text: str, kind: str, ex: str | None = None) -> Quantity:
    """Parse ``"<number> <unit>"`` of the given kind (see :data:`KINDS`) into SI; ``ex`` is the
    example shown in messages."""
    table, default_ex = KINDS[kind]
    ex = ex or default_ex
    readable = _readable(kind)
    if kind == "duration":
        hms = _HMS.match(text)
        if hms:
            h, mi, sec = hms.group(1), hms.group(2), hms.group(3)
            number = int(h) * 3600 + int(mi) * 60 + Fraction(sec)
            return Quantity(si=float(number), number=number, unit="s", factor=1.0)
        if re.match(r"^ *[0-9]{1,6}:[0-9]{1,6}:[0-9]{1,6}(?:\.[0-9]{0,9})? *$", text):
            raise UnitError(f"{text!r}: minutes and seconds must be below 60; write e.g. "
                            "'01:15:00'")
    m = _QUANTITY.match(plain_minus(text))
    if not m:
        raise UnitError(f"{text!r} is not a number with a unit; write e.g. {ex!r}")
    unit = m.group("unit")
    if unit is None:
        raise UnitError(f"{text!r} has no unit; write e.g. {ex!r}")
    unit = _ALIASES.get(unit, unit)
    if unit not in table:
        other = unit_kind(unit)
        units = ", ".join(table)
        if other is not None:
            raise UnitError(f"{text!r} is {_article(_readable(other))}, expected "
                            f"{_article(readable)} in {units}; write e.g. {ex!r}")
        raise UnitError(f"unknown unit {m.group('unit')!r} for {_article(readable)}; use one of "
                        f"{units}, e.g. {ex!r}")
    num = m.group("num")
    mant, _, exp = num.lower().partition("e")
    # Bound the digits before Fraction and int() see them (int() refuses over 4300 digits).
    if len(exp) > 8 or len(mant) > 40:
        raise UnitError(f"{text!r} is not a plausible number; write e.g. {ex!r}")
    if exp and abs(int(exp)) > 400:
        if int(exp) > 0 and mant.strip("+-0.") != "":
            raise UnitError(f"{text!r} is not finite; write e.g. {ex!r}")
        raise UnitError(f"{text!r} is not a plausible number; write e.g. {ex!r}")
    number = Fraction(num)
    try:
        si = float(number) * table[unit]
    except OverflowError:
        si = math.inf
    if not math.isfinite(si):
        raise UnitError(f"{text!r} is not finite; write e.g. {ex!r}")
    return Quantity(si=si, number=number, unit=unit, factor=table[unit])


def is_hms(text: str) -> bool:
    """Whether ``text`` is a duration written as hours:minutes:seconds."""
    return _HMS.match(text) is not None


def units_of(kind: str) -> list[str]:
    """Every unit spelling :func:`parse_quantity` accepts for ``kind`` (aliases included)."""
    table = KINDS[kind][0]
    return list(table) + [a for a, u in _ALIASES.items() if u in table]


def quantity_pattern(kind: str) -> str:
    """The regular expression (for the JSON Schema) of the text :func:`parse_quantity` reads as
    a ``kind``: a number with one of its units; for durations also hours:minutes:seconds."""
    alts = "|".join(re.escape(u) for u in sorted(units_of(kind), key=len, reverse=True))
    number = NUMBER.replace("[+-]", "[+\\-\u2212]")
    pattern = rf"^\s*{number}\s*(?:{alts})\s*$"
    return f"{pattern}|{HMS_PATTERN}" if kind == "duration" else pattern


def period_ns(rate: Quantity) -> int:
    """Sample period in integer ns of a rate; raises if it is not a whole number of ns."""
    hz = rate.number * Fraction(KINDS["frequency"][0][rate.unit]).limit_denominator(1)
    if hz <= 0:
        raise UnitError("the rate must be positive; write e.g. '10 Hz'")
    period = Fraction(10**9) / hz
    if period.denominator != 1:
        raise UnitError(f"{float(hz):g} Hz has a period of {float(period):.3f} ns, not a whole "
                        f"number of ns; use a rate whose period is, e.g. '10 Hz', '8 Hz' or '2 Hz'")
    return int(period)


# Sexagesimal angles, as people paste them: RA in hours, Dec in degrees. One regular
# expression per coordinate is both the parser's and the JSON Schema's (``fastplan schema``), so
# the two accept the same text; only the value ranges (minutes below 60, RA below 24 h, Dec
# within 90 deg) are checked in code. Spaces are ASCII spaces, digits ASCII digits.
MINUS = "\u2212"      # the Unicode minus sign of typeset catalogues (SIMBAD, Wikipedia)
_SIGN = "[+\\-\u2212]?"
_N = "[0-9]+"
_F = "[0-9]+(?:\\.[0-9]*)?"       # the last component may carry a decimal fraction


def _marked(m1: str, m2: str, m3: str) -> str:
    """``A<m1>``, ``A<m1>B<m2>`` and ``A<m1>B<m2>C<m3>`` (the last mark optional after the
    first), spaces allowed around the marks."""
    return (f"{_F} *(?:{m1})|{_N} *(?:{m1}) *{_F} *(?:{m2})?|"
            f"{_N} *(?:{m1}) *{_N} *(?:{m2}) *{_F} *(?:{m3})?")


_SEPARATED = f"{_N}:{_F}|{_N}:{_N}:{_F}|{_N} +{_F}|{_N} +{_N} +{_F}"
RA_PATTERN = f"^ *{_SIGN}(?:{_marked('h|ʰ', 'm|ᵐ', 's|ˢ')}|{_SEPARATED}) *$"
_ARC = ("d|°", "m|′|'", 's|″|"|' + "''")     # marks of degrees, minutes, seconds of arc
DEC_PATTERN = f"^ *{_SIGN}(?:{_marked(*_ARC)}|{_SEPARATED}) *$"
_RA = re.compile(RA_PATTERN)
_DEC = re.compile(DEC_PATTERN)
_COMPONENT = re.compile(r"[0-9]+(?:\.[0-9]*)?")


class RangeError(UnitError):
    """Well-formed text whose value is out of range (the JSON Schema cannot tell)."""


def plain_minus(text: str) -> str:
    """The text with a Unicode minus sign written as ASCII '-'."""
    return text.replace(MINUS, "-")


def _sexagesimal(text: str, regex: re.Pattern) -> float | None:
    """Degrees or hours of a sexagesimal ``text`` matching ``regex``; None if it does not."""
    if not regex.match(text):
        return None
    body = plain_minus(text).strip()
    parts = [float(x) for x in _COMPONENT.findall(body)]
    if any(x >= 60 for x in parts[1:]):
        raise RangeError(f"{text!r}: minutes and seconds must be below 60")
    value = sum(x / 60.0 ** k for k, x in enumerate(parts))
    return -value if body.startswith("-") else value


def parse_ra(text: str) -> float:
    """Right ascension (rad) from ``05h34m31.94s``, ``05:34:31.94``, ``05 34 31.94``,
    ``5.5758 h`` or an angle such as ``83.633 deg``; the result lies in [0, 2 pi)."""
    hours = _sexagesimal(text, _RA)
    if hours is not None:
        if hours < 0 or hours >= 24:
            raise RangeError(f"right ascension {text!r} must lie in 0h..24h")
        return hours * math.pi / 12.0
    try:
        value = parse_quantity(text, "angle").si
    except UnitError:
        raise UnitError(f"{text!r} is not a right ascension; write e.g. '05h34m31.94s', "
                        f"'05:34:31.94', '05 34 31.94' or '83.633 deg'") from None
    if value < 0 or value >= 2 * math.pi:
        raise RangeError(f"right ascension {text!r} must lie in 0..360 deg")
    return value


def parse_dec(text: str) -> float:
    """Declination (rad) from ``+22d00m52.2s``, ``+22°00′52.2″``, ``+22:00:52.2``,
    ``+22 00 52.2`` or ``22.0145 deg``."""
    deg = _sexagesimal(text, _DEC)
    if deg is None:
        try:
            value = parse_quantity(text, "angle").si
        except UnitError:
            raise UnitError(f"{text!r} is not a declination; write e.g. '+22d00m52.2s', "
                            f"'+22:00:52.2', '+22 00 52.2' or '22.0145 deg'") from None
    else:
        value = math.radians(deg)
    if abs(value) > math.pi / 2 + 1e-15:
        raise RangeError(f"declination {text!r} lies beyond +-90 deg")
    return value


def beyond(value: float, limit: float, digits: int = 6) -> tuple[str, str]:
    """The texts of a value beyond its limit, with at least ``digits`` significant digits and
    as many more as it takes for the two to differ (a zenith angle of 40.00004 deg is not
    "40 deg, beyond its limit of 40 deg")."""
    for d in range(digits, 18):
        a, b = f"{value:.{d}g}", f"{limit:.{d}g}"
        if a != b:
            return a, b
    return a, b


# Time: integer ns since the Unix epoch (UTC) at the edges, float seconds inside the maths.
NS = 1_000_000_000
"""Nanoseconds in a second."""

DAY_NS = 86_400 * NS
"""Nanoseconds in a day of UTC (no leap seconds: Unix time)."""


def utc(t_ns: int, digits: int = 0, exact: bool = False) -> str:
    """ISO 8601 UTC text of ``t_ns`` (integer ns since the Unix epoch), e.g.
    ``2026-12-13T16:00:00Z``: the second with ``digits`` decimals (0 to 9, truncated;
    3 gives milliseconds), or with ``exact`` every decimal up to the last that is not zero
    (none for a whole second)."""
    import datetime as _dt
    sec, frac = divmod(int(t_ns), NS)
    text = _dt.datetime.fromtimestamp(sec, _dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    if exact:
        decimals = f".{frac:09d}".rstrip("0") if frac else ""
    else:
        decimals = f".{frac // 10 ** (9 - digits):0{digits}d}" if digits else ""
    return text + decimals + "Z"
