"""iers.RowsOnDemand (the bundled table parsed around the days a plan asks for) gives exactly
what the whole parsed table gives, and hands anything unusual to the whole table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.input import iers
from fastplan_cli.units import DAY_NS

DATA = Path(__file__).parent / "data"
MJD0_NS = -40587 * DAY_NS          # Unix ns of MJD 0


def _ns(mjd: float) -> int:
    return MJD0_NS + int(round(mjd * DAY_NS))


def _same(rows: iers.RowsOnDemand, full: iers.IersTable, t_ns: int):
    try:
        want = full.orientation_at(t_ns)
    except iers.EopRangeError as exc:
        with pytest.raises(iers.EopRangeError) as info:
            rows.orientation_at(t_ns)
        assert str(info.value) == str(exc)
        return
    assert rows.orientation_at(t_ns) == want       # dataclass: every field, exactly


def _instants(full: iers.IersTable, n: int, seed: int):
    rng = np.random.default_rng(seed)
    first, last = full.first_mjd, full.last_mjd
    mjd = list(rng.uniform(first - 30, last + 30, n))
    mjd += [first, first + 0.5, first + 2.99, last, last - 0.5, last - 3.5, last + 1e-6]
    mjd += list(full.mjd_utc[:: max(1, full.mjd_utc.size // 50)])       # on nodes
    p = full.first_predicted_mjd
    if p is not None:
        mjd += [p - 1.0, p - 0.5, p, p + 0.5]
    return [_ns(m) for m in mjd]


def test_bundled_table_on_demand_equals_whole():
    full = iers.bundled_astropy_table()
    rows = iers.bundled_astropy_rows()
    if full is None:
        pytest.skip("astropy-iers-data is not installed")
    for t in _instants(full, 400, 1):
        _same(rows, full, t)
    # Leap-second days (2016-12-31, 2015-06-30) and their neighbours.
    for mjd in (57752.5, 57753.0, 57753.99999, 57754.0, 57203.5, 57204.0, 57204.5):
        _same(rows, full, _ns(mjd))
    # It parsed windows, not the whole file, for instants well inside.
    fresh = iers.bundled_astropy_rows()
    fresh.orientation_at(_ns(full.first_mjd + 1000.25))
    assert "full" not in fresh._cache


@pytest.mark.parametrize("name", ["finals2000A_leap2016.txt", "finals2000A_predicted.txt"])
def test_fixtures_on_demand_equal_whole(name):
    data = (DATA / name).read_bytes()
    full = iers.parse_finals2000a(data, name)
    rows = iers.RowsOnDemand(data, name)
    for t in _instants(full, 200, 2):
        _same(rows, full, t)


def test_unusual_files_go_to_the_whole_table():
    data = (DATA / "finals2000A_leap2016.txt").read_bytes()
    lines = data.splitlines(keepends=True)
    # A missing day: the window would be off by one, so the whole table answers.
    gap = b"".join(lines[:5] + lines[6:])
    full = iers.parse_finals2000a(gap, "gap")
    rows = iers.RowsOnDemand(gap, "gap")
    for t in _instants(full, 100, 3):
        _same(rows, full, t)
    # Lines of different lengths: not fixed width at all.
    ragged = b"".join(lines[:4] + [lines[4].rstrip(b"\n") + b"  \n"] + lines[5:])
    rows = iers.RowsOnDemand(ragged, "ragged")
    full = iers.parse_finals2000a(ragged, "ragged")
    for t in _instants(full, 50, 4):
        _same(rows, full, t)
