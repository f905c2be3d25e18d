"""IERS finals2000A parsing and interpolation (fixtures cut from astropy-iers-data)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fastplan_cli.sky import astrometry as A
from fastplan_cli.units import NS
from fastplan_cli.input import iers
from fastplan_cli.errors import RequestError

DATA = Path(__file__).parent / "data"
LEAP = DATA / "finals2000A_leap2016.txt"
PREDICTED = DATA / "finals2000A_predicted.txt"


def test_parse_prefers_bulletin_b():
    table = iers.load_finals2000a(LEAP)
    assert table.first_mjd == 57748.0 and table.last_mjd == 57762.0
    assert len(table.mjd_utc) == 15
    # First row: Bulletin A 0.091175 0.264593 -0.4035526, Bulletin B 0.091182 0.264608 -0.4035274.
    dut1, xp, yp = table.at(57748.0)
    assert dut1 == pytest.approx(-0.4035274, abs=1e-12)
    assert xp == pytest.approx(0.091182 * A.ARCSEC, abs=1e-15)
    assert yp == pytest.approx(0.264608 * A.ARCSEC, abs=1e-15)
    assert table.first_predicted_mjd is None
    # The file by name and content, not the path as typed.
    import hashlib
    assert table.source == f"{LEAP.name} (sha256 " \
        f"{hashlib.sha256(LEAP.read_bytes()).hexdigest()[:16]})"
    import os
    here = os.getcwd()
    try:
        os.chdir(LEAP.parent)
        assert iers.load_finals2000a(LEAP.name).source == table.source
    finally:
        os.chdir(here)


def test_interpolation_is_linear_between_rows():
    table = iers.load_finals2000a(PREDICTED)
    d0, x0, y0 = table.at(61353.0)
    d1, x1, y1 = table.at(61354.0)
    d, x, y = table.at(61353.25)
    assert d == pytest.approx(0.75 * d0 + 0.25 * d1, abs=1e-12)
    assert x == pytest.approx(0.75 * x0 + 0.25 * x1, abs=1e-18)
    assert y == pytest.approx(0.75 * y0 + 0.25 * y1, abs=1e-18)
    # Bulletin A only in this stretch of the file: PM-x 0.127069 arcsec on MJD 61353.
    assert x0 == pytest.approx(0.127069 * A.ARCSEC, abs=1e-15)
    dut1, xp, yp = table.at([61353.0, 61353.25])
    assert dut1.shape == (2,) and dut1[1] == pytest.approx(d)


def test_interpolation_across_the_2016_leap_second():
    table = iers.load_finals2000a(LEAP)
    before, _, _ = table.at(57753.0)   # 2016-12-31, UT1-UTC about -0.408 s
    after, _, _ = table.at(57754.0)    # 2017-01-01, UT1-UTC about +0.591 s
    assert after - before == pytest.approx(1.0, abs=0.01)
    # Halfway through the leap day UT1-UTC is the mean of UT1-TAI, not of UT1-UTC (which
    # would be +0.09 s, wrong by half a second).
    mid, _, _ = table.at(57753.5)
    assert mid == pytest.approx(0.5 * (before + after - 1.0), abs=1e-9)
    # Approaching midnight UT1-UTC runs into the pre-leap value; just after it jumps by 1 s.
    late, _, _ = table.at(57753.0 + 86399.0 / 86400.0)
    assert late == pytest.approx(after - 1.0, abs=1e-5)


def test_predictions_and_trailing_rows_without_values():
    table = iers.load_finals2000a(PREDICTED)
    assert table.last_mjd == 61363.0  # the three value-less rows at the end are dropped
    assert table.first_predicted_mjd == 61357.0
    assert not table.is_predicted(61356.0)
    assert table.is_predicted(61356.5)
    assert table.is_predicted([61353.0, 61360.0])
    eo = table.orientation_at(int((61355.5 - 40587.0) * 86400) * NS)
    assert isinstance(eo, A.EarthOrientation)
    assert "measured" in eo.source and PREDICTED.name in eo.source
    assert eo.dut1_s == pytest.approx(table.at(61355.5)[0])
    eo = table.orientation_at(int((61358.0 - 40587.0) * 86400) * NS)
    assert "predicted" in eo.source


def test_outside_the_table_raises_a_clear_error():
    table = iers.load_finals2000a(LEAP)
    assert not table.covers(57763.0)
    with pytest.raises(iers.EopRangeError) as err:
        table.at(57763.0)
    assert err.value.first_mjd == 57748.0 and err.value.last_mjd == 57762.0
    assert "2017-01-10" in str(err.value) and "outside" in str(err.value)
    with pytest.raises(iers.EopRangeError):
        table.at([57750.0, 57000.0])


def _lines():
    return LEAP.read_text().splitlines()


def test_malformed_lines_are_all_reported_with_file_line_and_column():
    lines = _lines()
    lines[2] = lines[2][:58] + "  x.xxxxxx" + lines[2][68:]
    lines[2] = lines[2][:154] + "           " + lines[2][165:]  # force the Bulletin A value
    lines[4], lines[5] = lines[5], lines[4]                      # out of order
    with pytest.raises(RequestError) as err:
        iers.parse_finals2000a("\n".join(lines), "bad.txt")
    problems = err.value.problems
    assert [(p.file, p.line, p.column) for p in problems] == [("bad.txt", 3, 59),
                                                             ("bad.txt", 6, 8)]
    assert problems[0].field == "UT1-UTC (Bulletin A)"
    assert "'x.xxxxxx' is not a number" in problems[0].message
    assert "increasing date order" in problems[1].message
    assert str(err.value).startswith("error: bad.txt:3:59: UT1-UTC (Bulletin A):")


def test_short_lines_gaps_and_empty_files():
    lines = _lines()
    with pytest.raises(RequestError, match="too short"):
        iers.parse_finals2000a("\n".join(lines[:3] + [lines[3][:40]]), "short.txt")
    gap = lines[3][:16] + " " * (len(lines[3]) - 16)
    with pytest.raises(RequestError, match="may only end with such rows"):
        iers.parse_finals2000a("\n".join(lines[:3] + [gap] + lines[4:]), "gap.txt")
    with pytest.raises(RequestError, match="need at least 2"):
        iers.parse_finals2000a(lines[0], "one.txt")
    with pytest.raises(RequestError, match="not a number"):
        iers.parse_finals2000a("this is not an IERS file at all\n", "readme.txt")
    with pytest.raises(RequestError, match="cannot read"):
        iers.load_finals2000a(DATA / "no-such-file.txt")


def test_bundled_astropy_table():
    table = iers.bundled_astropy_table()
    if table is None:
        pytest.skip("astropy-iers-data is not installed")
    assert "astropy-iers-data" in table.source
    assert table.covers(iers.unix_ns_to_mjd(1_710_000_000 * NS))
    # The 2016 leap-second rows are the fixture's, so the values agree.
    fixture = iers.load_finals2000a(LEAP)
    assert table.at(57753.5) == pytest.approx(fixture.at(57753.5), abs=1e-15)
