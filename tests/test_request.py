"""The request parser: good inputs, and bad inputs with their exact error lines."""

import math
import textwrap

import pytest

from fastplan_cli.errors import RequestError
from fastplan_cli.input.request import parse_request

GOOD = """\
version: 1
config: fast
rate: 10 Hz
dut1: 0.1 s
polar_motion: {x: 0.09 arcsec, y: 0.35 arcsec}
atmosphere: {pressure: 887 hPa, temperature: 15 degC, humidity: 0.8}
start_from: park
observations:
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
    duration: 20 min
    rotation: 0 deg
  - name: b0329
    mode: track
    target: {ra: 03:32:59.37, dec: +54:34:43.6}
    start: 2026-12-14T02:00:00.5+08:00
    duration: 0.5 h
"""


def test_good_request():
    r = parse_request(GOOD.encode(), "good.yaml")
    assert r.period_ns == 100_000_000 and r.dut1_s == 0.1
    assert r.polar_motion == pytest.approx((0.09 / 206264.80624709636, 0.35 / 206264.80624709636))
    assert r.atmosphere.pressure_hpa == 887.0 and r.atmosphere.humidity == 0.8
    crab, b0329 = r.observations
    assert crab.start_ns == 1797177600 * 10**9 and crab.duration_s == 1200.0
    assert math.degrees(crab.target.ra) == pytest.approx(83.63308333, abs=1e-8)
    # Unquoted sexagesimal RA/Dec are read from the raw text, not as YAML 1.1 base-60 floats.
    assert math.degrees(b0329.target.ra) / 15 == pytest.approx(3 + 32 / 60 + 59.37 / 3600)
    assert math.degrees(b0329.target.dec) == pytest.approx(54 + 34 / 60 + 43.6 / 3600)
    assert b0329.start_ns == (1797177600 + 2 * 3600) * 10**9 + 500_000_000
    assert b0329.end_ns == b0329.start_ns + 1800 * 10**9


def test_defaults():
    r = parse_request(b"version: 1\nobservations:\n  - {name: a, mode: track, target: "
                      b"{ra: 1 deg, dec: 2 deg}, start: 2026-01-01T00:00:00Z, duration: 1 s}\n",
                      "d.yaml")
    assert r.config == "fast" and r.period_ns is None and r.atmosphere is None
    assert r.start_from.kind == "park" and r.observations[0].rotation is None


def errors(text: str) -> list[str]:
    with pytest.raises(RequestError) as exc:
        parse_request(textwrap.dedent(text).encode(), "r.yaml")
    return [p.format() for p in exc.value.problems]


OBS = "observations:\n  - name: a\n    mode: track\n    target: {ra: 1 deg, dec: 2 deg}\n" \
      "    start: 2026-01-01T00:00:00Z\n    duration: 1 min\n"


@pytest.mark.parametrize("text,expected", [
    ("version: 1\nrate: 3 Hz\n" + OBS,
     ["error: r.yaml:2:7: rate: 3 Hz has a period of 333333333.333 ns, not a whole number of "
      "ns; use a rate whose period is, e.g. '10 Hz', '8 Hz' or '2 Hz'"]),
    ("version: 1\ndut1: 0.1\n" + OBS, ["error: r.yaml:2:7: dut1: '0.1' has no unit; write "
                                       "e.g. '0.1 s'"]),
    ("version: 2\n" + OBS, ["error: r.yaml:1:10: version: 2 is above the maximum 1"]),
    (OBS, ["error: r.yaml:1:1: version: missing required key 'version'"]),
    ("version: 1\nobservation:\n  - name: a\n",
     ["error: r.yaml:1:1: observations: missing required key 'observations'",
      "error: r.yaml:2:1: observation: unknown key; did you mean 'observations'?"]),
    ("version: 1\nversion: 1\n" + OBS,
     ["error: r.yaml:2:1: version: duplicate key (first given on line 1); keep one"]),
    ("version: 1\n" + OBS.replace("mode: track", "mode: trak"),
     ["error: r.yaml:4:11: observations[0].mode: 'trak' is not one of track, otf, drift, onoff, basketweave, park; did you "
      "mean 'track'?"]),
    ("version: 1\n" + OBS.replace("1 min", "20:00"),
     ["error: r.yaml:7:15: observations[0].duration: '20:00' could be minutes:seconds or "
      "hours:minutes; write hours, minutes and seconds such as '00:20:00' or a unit, e.g. "
      "'20 min'"]),
    ("version: 1\n" + OBS.replace("1 min", "20 arcmin"),
     ["error: r.yaml:7:15: observations[0].duration: '20 arcmin' is an angle, expected a "
      "duration in s, ms, min, h; write e.g. '20 min'"]),
    ("version: 1\n" + OBS.replace("1 min", "-5 s"),
     ["error: r.yaml:7:15: observations[0].duration: '-5 s' must be greater than zero; write "
      "e.g. '20 min'"]),
    ("version: 1\n" + OBS.replace("00:00:00Z", "00:00:00"),
     ["error: r.yaml:6:12: observations[0].start: '2026-01-01T00:00:00' has no time zone; "
      "append 'Z' for UTC, e.g. '2026-01-01T00:00:00Z'"]),
    ("version: 1\n" + OBS.replace("01-01T00:00:00", "02-30T00:00:00"),
     ["error: r.yaml:6:12: observations[0].start: '2026-02-30T00:00:00Z' is not a valid date "
      "and time (day is out of range for month)"]),
    ("version: 1\n" + OBS.replace("T00:00:00", "T23:59:60"),
     ["error: r.yaml:6:12: observations[0].start: '2026-01-01T23:59:60Z' is a leap second, "
      "which cannot start or end a segment; write 23:59:59 or the next minute"]),
    ("version: 1\n" + OBS.replace("dec: 2 deg", "dec: 95 deg"),
     ["error: r.yaml:5:30: observations[0].target.dec: declination '95 deg' lies beyond "
      "+-90 deg"]),
    ("version: 1\n" + OBS.replace("name: a", "name: a/b"),
     ["error: r.yaml:3:11: observations[0].name: 'a/b' is not allowed; use 1-64 letters, "
      "digits, '+', '-', '.' or '_', not starting with '.' or '-'"]),
    ("version: 1\n" + OBS + OBS.replace("observations:\n", ""),
     ["error: r.yaml:8:5: observations[1].name: duplicate name 'a' (also observation line 3); "
      "names must be unique",
      "error: r.yaml:8:5: observations[1].start: 'a' overlaps 'a'; observations must be "
      "listed in time order without overlap"]),
    ("version: 1\nbase: &b {ra: 1 deg, dec: 2 deg}\n" + OBS.replace(
        "{ra: 1 deg, dec: 2 deg}", "*b"),
     ["error: r.yaml:2:7: YAML anchor &b is not allowed in a request; write the values out "
      "(and 1 more anchor or alias)"]),
    ("version: 1\nobservations: [\n", ["error: r.yaml:3:1: YAML syntax error: the file ends "
                                       "where a value is expected; close every '[' and '{'"]),
    ("", ["error: r.yaml:1:1: file is empty; a request starts with 'version: 1' and lists "
          "'observations:'"]),
    ("version: 1\nobservations: []\n",
     ["error: r.yaml:2:15: observations: needs at least 1 item(s)"]),
    ("version: 1\natmosphere: {pressure: 887 hPa, temperature: 15 degC, humidity: 80}\n" + OBS,
     ["error: r.yaml:2:65: atmosphere.humidity: 80 is above the maximum 1"]),
    ("version: 1\nstart_from: home\n" + OBS,
     ["error: r.yaml:2:13: start_from: 'home' is not one of park or a mapping"]),
])
def test_bad_requests(text, expected):
    assert errors(text) == expected


@pytest.mark.parametrize("rate,message", [
    ("3 Hz", "3 Hz has a period of 333333333.333 ns, not a whole number of ns; use a rate whose "
             "period is, e.g. '10 Hz', '8 Hz' or '2 Hz'"),
    ("2000 Hz", "'2000 Hz' is above the maximum 1000 Hz"),
])
def test_the_config_default_rate_is_checked_as_a_request_rate(rate, message):
    from pathlib import Path

    from fastplan_cli.input.config import config_from_bytes
    text = (Path(__file__).resolve().parents[1] / "configs" / "fast.yaml").read_text()
    old = "\n  rate: 10 Hz "
    assert text.count(old) == 1
    line = text[:text.index(old)].count("\n") + 2
    with pytest.raises(RequestError) as exc:
        config_from_bytes(text.replace(old, f"\n  rate: {rate} ").encode(), "c.yaml", "c.yaml")
    assert [p.format() for p in exc.value.problems] == \
        [f"error: c.yaml:{line}:9: defaults.rate: {message}"]


def test_binary_and_non_utf8():
    with pytest.raises(RequestError) as exc:
        parse_request(b"version: 1\n\x00\x01", "b.yaml")
    assert exc.value.problems[0].format() == \
        "error: b.yaml: file is binary (contains NUL bytes), not a YAML request"
    with pytest.raises(RequestError) as exc:
        parse_request(b"version: 1\nname: \xff\n", "u.yaml")
    assert exc.value.problems[0].format() == \
        "error: u.yaml:2:7: file is not UTF-8 text; save it as UTF-8"


def test_python_tags_are_refused():
    text = "version: 1\nx: !!python/object/apply:os.system ['true']\n" + OBS
    assert errors(text) == ["error: r.yaml:2:4: YAML tag tag:yaml.org,2002:python/object/apply:"
                            "os.system is not allowed in a request; remove it"]


# ------------------------------------------------------------------------------------------
# Input as astronomers write it (issue 19)


def one(obs_text: str):
    """The single observation of a request whose observation mapping is ``obs_text``."""
    text = "version: 1\nobservations:\n  - " + textwrap.indent(textwrap.dedent(obs_text),
                                                          "    ").lstrip()
    return parse_request(text.encode(), "r.yaml").observations[0]


TRACK = """\
name: {name}
mode: {mode}
target: {{ra: {ra}, dec: {dec}{extra}}}
start: {start}
duration: {duration}
"""


def track(name="a", mode="track", ra="1 deg", dec="2 deg", extra="",
          start="2026-12-13T16:00:00Z", duration="1 min"):
    return one(TRACK.format(name=name, mode=mode, ra=ra, dec=dec, extra=extra, start=start,
                            duration=duration))


@pytest.mark.parametrize("name", ["B0329+54-timing", "J1745-2900", "3c48", "NGC_1275.a",
                                  "PSR+B1133+16", "_x", "+x", "a..b"])
def test_names_as_sources_are_written(name):
    assert track(name=name).name == name


@pytest.mark.parametrize("ra, hours", [
    ('"13 31 08.29"', 13 + 31 / 60 + 8.29 / 3600), ("13.519 h", 13.519), ("13.519h", 13.519),
    ('"05ʰ34ᵐ31.94ˢ"', 5 + 34 / 60 + 31.94 / 3600),
    ('"5h 34m 31.94s"', 5 + 34 / 60 + 31.94 / 3600),
    ('"13 31"', 13 + 31 / 60), ('"05:34.5"', 5 + 34.5 / 60)])
def test_right_ascension_as_pasted(ra, hours):
    assert math.degrees(track(ra=ra).target.ra) / 15 == pytest.approx(hours, abs=1e-12)


@pytest.mark.parametrize("dec, deg", [
    ('"+22°00′52.2″"', 22 + 52.2 / 3600), ("\"+22°00'52.2\\\"\"", 22 + 52.2 / 3600),
    ("'+22°00''52.2\"'", 22 + 52.2 / 3600), ('"−05 23 28"', -(5 + 23 / 60 + 28 / 3600)),
    ('"−05:23:28"', -(5 + 23 / 60 + 28 / 3600)), ('"−5.3911 deg"', -5.3911),
    ('"22.0145°"', 22.0145), ('"-00 30 00"', -0.5), ("+22d 00m 52.2s", 22 + 52.2 / 3600)])
def test_declination_as_pasted(dec, deg):
    assert math.degrees(track(dec=dec).target.dec) == pytest.approx(deg, abs=1e-12)


@pytest.mark.parametrize("mode, canonical", [("TRACK", "track"), ("tracking", "track"),
                                             ("multibeamotf", "otf"), ("OTF", "otf"),
                                             ("onthefLYmapping", "otf")])
def test_modes_ignore_case(mode, canonical):
    """A mode in any case (the corpus' 114-mode-wrong-case, 'TRACK', is now valid)."""
    if canonical == "track":
        assert track(mode=mode).mode == "track"
        return
    obs = one(f"""\
        name: m
        mode: {mode}
        target: {{ra: 1 deg, dec: 2 deg}}
        start: 2026-12-13T16:00Z
        scan: {{direction: RA, speed: 15 arcsec/s, length: 30 arcmin, rows: 2,
                spacing: 21.66 arcmin, pattern: ZigZag}}
        """)
    assert obs.mode == "otf" and obs.scan.direction == "ra" and obs.scan.pattern == "zigzag"


@pytest.mark.parametrize("start, ns", [("2026-12-13T16:00Z", 1797177600 * 10**9),
                                       ("2026-12-13T16:00+08:00", (1797177600 - 8 * 3600) * 10**9),
                                       ("2026-12-13 16:00Z", 1797177600 * 10**9)])
def test_times_without_seconds(start, ns):
    assert track(start=start).start_ns == ns


@pytest.mark.parametrize("duration, s", [('"00:10:00"', 600.0), ("00:10:00", 600.0),
                                         ("01:30:00", 5400.0), ('"0:00:01.5"', 1.5),
                                         ("20 minutes", 1200.0)])
def test_durations_as_clock_time(duration, s):
    # Unquoted 01:30:00 is a base-60 integer to YAML 1.1; it is read from the raw text.
    assert track(duration=duration).duration_s == s


@pytest.mark.parametrize("epoch, years", [("J2000", 2000.0), ("J2016.0", 2016.0),
                                          ("j1991.25", 1991.25), ("2016.0", 2016.0),
                                          ("2000", 2000.0)])
def test_julian_epochs(epoch, years):
    assert track(extra=f", epoch: {epoch}").target.epoch == years


def test_with_angle_modes_take_rotation():
    obs = one("""\
        name: a
        mode: TrackingWithAngle
        target: {ra: 1 deg, dec: 2 deg}
        start: 2026-12-13T16:00Z
        duration: 1 min
        rotation: 23.4 deg
        """)
    assert obs.mode == "track" and obs.rotation == pytest.approx(math.radians(23.4))


def test_park_until_and_duration():
    text = OBS + ("  - {name: p, mode: park, until: 2026-01-01T01:00Z}\n"
                  "  - {name: q, mode: park, start: 2026-01-01T02:00Z, duration: 30 min}\n")
    _, p, q = parse_request(("version: 1\n" + text).encode(), "r.yaml").observations
    assert p.until_ns == 1767229200 * 10**9 and p.duration_s is None and p.end_ns == p.until_ns
    assert q.duration_s == 1800.0 and q.until_ns is None
    # Whatever follows a park with 'until' must start after it.
    bad = OBS + ("  - {name: p, mode: park, until: 2026-01-01T01:00Z}\n"
                 "  - {name: b, mode: track, target: {ra: 1 deg, dec: 2 deg}, "
                 "start: 2026-01-01T00:30:00Z, duration: 1 min}\n")
    assert errors("version: 1\n" + bad) == [
        "error: r.yaml:9:5: observations[2].start: 'b' overlaps 'p'; observations must be "
        "listed in time order without overlap"]
