import math

import pytest

from fastplan_cli import units


@pytest.mark.parametrize("text,kind,si", [
    ("15 arcsec/s", "angular_rate", 15 / 3600 * math.pi / 180),
    ("20 min", "duration", 1200.0), ("1.5 h", "duration", 5400.0),
    ("400 mm/s", "speed", 0.4), ("25 mm/s^2", "acceleration", 0.025),
    ("5 mm/s^3", "jerk", 0.005), ("10 Hz", "frequency", 10.0), ("887 hPa", "pressure_hpa", 887),
    ("-5 degC", "temperature_c", -5.0), ("120 kN", "force", 1.2e5), ("1.0e8 N", "force", 1e8),
    ("21.66 arcmin", "angle", 21.66 / 60 * math.pi / 180), ("30 t", "mass", 3e4),
])
def test_quantities(text, kind, si):
    assert units.parse_quantity(text, kind).si == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize("text,kind,message", [
    ("15", "duration", "'15' has no unit; write e.g. '20 min'"),
    ("20 arcmin", "duration",
     "'20 arcmin' is an angle, expected a duration in s, ms, min, h; write e.g. '20 min'"),
    ("nan s", "duration", "'nan s' is not a number with a unit; write e.g. '20 min'"),
    ("inf s", "duration", "'inf s' is not a number with a unit; write e.g. '20 min'"),
    ("1e999 s", "duration", "'1e999 s' is not finite; write e.g. '20 min'"),
    ("3 parsec", "length", "unknown unit 'parsec' for a length; use one of m, mm, cm, km, "
                           "e.g. '4.5 m'"),
])
def test_quantity_errors(text, kind, message):
    with pytest.raises(units.UnitError) as exc:
        units.parse_quantity(text, kind)
    assert str(exc.value) == message


def test_period_must_be_whole_ns():
    assert units.period_ns(units.parse_quantity("10 Hz", "frequency")) == 100_000_000
    assert units.period_ns(units.parse_quantity("1.6 Hz", "frequency")) == 625_000_000
    with pytest.raises(units.UnitError, match="not a whole number of ns"):
        units.period_ns(units.parse_quantity("3 Hz", "frequency"))


T = 1_797_177_600 * units.NS + 987_654_321     # 2026-12-13T16:00:00.987654321Z


@pytest.mark.parametrize("t_ns,kw,text", [
    (T, {}, "2026-12-13T16:00:00Z"),
    (T, {"digits": 3}, "2026-12-13T16:00:00.987Z"),         # truncated, not rounded
    (T, {"digits": 9}, "2026-12-13T16:00:00.987654321Z"),
    (T - 321, {"exact": True}, "2026-12-13T16:00:00.987654Z"),
    (T - 987_654_321, {"exact": True}, "2026-12-13T16:00:00Z"),
    (T - 987_654_321, {"digits": 3}, "2026-12-13T16:00:00.000Z"),
    (units.DAY_NS - 1, {"digits": 3}, "1970-01-01T23:59:59.999Z"),
])
def test_utc_text_of_an_instant(t_ns, kw, text):
    assert units.utc(t_ns, **kw) == text


@pytest.mark.parametrize("text,deg", [
    ("05h34m31.94s", (5 + 34 / 60 + 31.94 / 3600) * 15), ("05:34:31.94", 83.63308333333333),
    ("83.633 deg", 83.633), ("0h", 0.0), ("23:59:59.999", 359.99999583333333)])
def test_ra(text, deg):
    assert math.degrees(units.parse_ra(text)) == pytest.approx(deg, abs=1e-12)


@pytest.mark.parametrize("text,deg", [
    ("+22d00m52.2s", 22 + 52.2 / 3600), ("-00:30:00", -0.5), ("+22:00:52.2", 22.0145),
    ("-89.5 deg", -89.5), ("90 deg", 90.0)])
def test_dec(text, deg):
    assert math.degrees(units.parse_dec(text)) == pytest.approx(deg, abs=1e-12)


@pytest.mark.parametrize("text", ["24h00m00s", "25:00:00", "05h61m00s", "-1 deg", "12 parsec"])
def test_bad_ra(text):
    with pytest.raises(units.UnitError):
        units.parse_ra(text)


@pytest.mark.parametrize("text", ["+95d00m00s", "91 deg", "-90:00:01", "22h"])
def test_bad_dec(text):
    with pytest.raises(units.UnitError):
        units.parse_dec(text)


@pytest.mark.parametrize("text", ["9" * 5000 + ":00:00", "00:00:01." + "0" * 10000])
def test_clock_durations_bound_their_digits(text):
    """No ValueError from int()'s 4300-digit cap: a clean refusal."""
    with pytest.raises(units.UnitError):
        units.parse_quantity(text, "duration")
