"""Earth orientation (UT1-UTC, polar motion) from IERS finals2000A files.

Format: the fixed-width IERS ``finals2000A.all`` / ``.data`` / ``.daily`` records (the
IERS Rapid Service / Bulletin A product), one line per day at 0h UTC. Columns used (1-based):

====== ============================================ =========
cols   field                                        unit
====== ============================================ =========
8-15   MJD (UTC)
17     polar-motion flag, I (IERS) or P (prediction)
19-27  PM-x, Bulletin A                             arcsec
38-46  PM-y, Bulletin A                             arcsec
58     UT1-UTC flag, I or P
59-68  UT1-UTC, Bulletin A                          s
135-144 PM-x, Bulletin B                            arcsec
145-154 PM-y, Bulletin B                            arcsec
155-165 UT1-UTC, Bulletin B                         s
====== ============================================ =========

Choice: where a Bulletin B value is present it is used in place of the Bulletin A one (B is the
final, smoothed combination; astropy's ``IERS_A`` makes the same choice), field by field.
Rows at the end of the file with no values (finals2000A.all lists dates a little past its
predictions) are dropped; a row without values followed by rows with values is an error.

Interpolation is linear in MJD, as astropy does. UT1-UTC jumps by +1 s at each leap second, so
the table stores UT1-TAI (smooth) and adds back TAI-UTC (``erfa.dat``) at the instant asked for.
The file's jumps are checked against ERFA's leap-second table.

:func:`load_finals2000a` and :func:`bundled_astropy_table` read files; :func:`parse_finals2000a`
parses text and is pure.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import erfa
import numpy as np

from fastplan_cli.sky.astrometry import ARCSEC, EarthOrientation
from fastplan_cli.units import DAY_NS
from fastplan_cli.errors import FastplanError, Problem, RequestError

__all__ = [
    "IersTable",
    "EopRangeError",
    "parse_finals2000a",
    "load_finals2000a",
    "bundled_astropy_table",
    "bundled_astropy_rows",
    "RowsOnDemand",
]

_MJD_UNIX_EPOCH = 40587.0


class EopRangeError(FastplanError):
    """An instant outside the span of an :class:`IersTable` (the caller may fall back)."""

    def __init__(self, message: str, *, mjd: float, first_mjd: float, last_mjd: float,
                 source: str):
        self.mjd = mjd
        self.first_mjd = first_mjd
        self.last_mjd = last_mjd
        self.source = source
        super().__init__(message)


@dataclass(frozen=True, eq=False)
class IersTable:
    """Daily Earth orientation values, interpolated with :meth:`at`.

    ``mjd_utc`` row dates (MJD, UTC, increasing); ``ut1_tai_s`` UT1-TAI in s; ``xp_rad``,
    ``yp_rad`` polar motion in rad; ``predicted`` True where the UT1-UTC value is a prediction
    (flag P); ``source`` names the file.
    """

    mjd_utc: np.ndarray
    ut1_tai_s: np.ndarray
    xp_rad: np.ndarray
    yp_rad: np.ndarray
    predicted: np.ndarray
    source: str

    @property
    def first_mjd(self) -> float:
        return float(self.mjd_utc[0])

    @property
    def last_mjd(self) -> float:
        return float(self.mjd_utc[-1])

    @property
    def first_predicted_mjd(self) -> float | None:
        """MJD of the first predicted row, or None if every row is measured."""
        idx = np.nonzero(self.predicted)[0]
        return float(self.mjd_utc[idx[0]]) if idx.size else None

    def covers(self, mjd_utc) -> bool:
        """True if every ``mjd_utc`` lies within the table."""
        m = np.asarray(mjd_utc, dtype=np.float64)
        return bool(np.all((m >= self.mjd_utc[0]) & (m <= self.mjd_utc[-1])))

    def is_predicted(self, mjd_utc) -> bool:
        """True if interpolating at any ``mjd_utc`` uses a predicted row."""
        m = np.atleast_1d(np.asarray(mjd_utc, dtype=np.float64))
        lo = np.clip(np.searchsorted(self.mjd_utc, m, side="right") - 1, 0,
                     len(self.mjd_utc) - 2)
        return bool(np.any(self.predicted[lo] | (self.predicted[lo + 1] & (m > self.mjd_utc[lo]))))

    def at(self, mjd_utc):
        """(dut1_s, xp_rad, yp_rad) at ``mjd_utc`` (UTC MJD, float or array), linear in time.

        Raises :class:`EopRangeError` if any instant lies outside the table.
        """
        m = np.asarray(mjd_utc, dtype=np.float64)
        if not self.covers(m):
            bad = m[(m < self.mjd_utc[0]) | (m > self.mjd_utc[-1])] if m.ndim else m
            first_bad = float(np.ravel(bad)[0])
            raise EopRangeError(
                f"Earth orientation: MJD {first_bad:.5f} ({_mjd_to_date(first_bad)}) is outside "
                f"the IERS table {self.source} (MJD {self.first_mjd:.2f} "
                f"({_mjd_to_date(self.first_mjd)}) to {self.last_mjd:.2f} "
                f"({_mjd_to_date(self.last_mjd)})); give a newer finals2000A file or "
                "state UT1-UTC and polar motion explicitly",
                mjd=first_bad, first_mjd=self.first_mjd, last_mjd=self.last_mjd,
                source=self.source)
        ut1_tai = np.interp(m, self.mjd_utc, self.ut1_tai_s)
        dut1 = ut1_tai + _tai_utc_s(m)
        xp = np.interp(m, self.mjd_utc, self.xp_rad)
        yp = np.interp(m, self.mjd_utc, self.yp_rad)
        if m.ndim == 0:
            return float(dut1), float(xp), float(yp)
        return dut1, xp, yp

    def orientation_at(self, t_ns: int) -> EarthOrientation:
        """:class:`EarthOrientation` for the instant ``t_ns`` (UTC ns since the Unix epoch).

        Its ``source`` names the file and says when predicted values were used.
        """
        mjd = unix_ns_to_mjd(t_ns)
        dut1, xp, yp = self.at(mjd)
        note = "predicted" if self.is_predicted(mjd) else "measured"
        return EarthOrientation(dut1, xp, yp,
                                f"IERS {self.source}, interpolated at MJD {mjd:.4f} ({note})")


def unix_ns_to_mjd(t_ns) -> float | np.ndarray:
    """UTC MJD of Unix-epoch UTC nanoseconds (leap seconds aside, which Unix time leaves out)."""
    t = np.asarray(t_ns, dtype=np.int64)
    days, rem = np.divmod(t, DAY_NS)
    out = _MJD_UNIX_EPOCH + days + rem / DAY_NS
    return float(out) if out.ndim == 0 else out


def _mjd_to_date(mjd: float) -> str:
    try:
        y, m, d, _ = erfa.jd2cal(2400000.5, mjd)
    except Exception:  # noqa: BLE001 (a far-off date only makes the message less helpful)
        return "?"
    return f"{int(y):04d}-{int(m):02d}-{int(d):02d}"


def _tai_utc_s(mjd) -> np.ndarray:
    """TAI-UTC (s) at UTC MJD(s) from ERFA's leap-second table."""
    m = np.asarray(mjd, dtype=np.float64)
    y, mo, d, frac = erfa.jd2cal(2400000.5, m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)  # "dubious year" past ERFA's table
        return erfa.dat(y, mo, d, frac)


# Column slices (0-based, end exclusive) of the finals2000A format.
_MJD = (7, 15)
_PM_FLAG = 16
_PMX_A = (18, 27)
_PMY_A = (37, 46)
_UT1_FLAG = 57
_UT1_A = (58, 68)
_PMX_B = (134, 144)
_PMY_B = (144, 154)
_UT1_B = (154, 165)


def _field(line: str, cols: tuple[int, int]) -> str:
    return line[cols[0]:cols[1]].strip()


def _fixed_width(text: str | bytes) -> np.ndarray | None:
    """The file as an (N, width) array of bytes when every line has the same length (as IERS
    writes them), else None."""
    if isinstance(text, bytes):
        data = text
        if not data.isascii():
            return None
    else:
        try:
            data = text.encode("ascii")
        except UnicodeEncodeError:
            return None
    width = data.find(b"\n") + 1
    if width < _UT1_B[1] + 1 or len(data) % width or data[-1:] != b"\n":
        return None
    rows = np.frombuffer(data, dtype=np.uint8).reshape(-1, width)
    if np.any(rows[:, -1] != ord("\n")) or np.any(rows[:, :-1] == ord("\r")):
        return None
    return rows


def _numbers(rows: np.ndarray, cols: tuple[int, int]):
    """The field ``cols`` of every row as floats, and where it is blank."""
    field = np.ascontiguousarray(rows[:, cols[0]:cols[1]])
    blank = np.all(field == ord(" "), axis=1)
    values = np.zeros(field.shape[0])
    text = field[~blank].view(f"S{cols[1] - cols[0]}")[:, 0]
    values[~blank] = text.astype(np.float64)
    return values, blank


def _parse_vectorised(text: str | bytes, source: str) -> IersTable | None:
    """:func:`parse_finals2000a` for a well-formed file, column by column with numpy (20 ms for
    the 20 000 rows of finals2000A.all instead of 0.3 s line by line). None when anything is
    unusual, for the line-by-line parser to report it exactly."""
    rows = _fixed_width(text)
    if rows is None:
        return None
    try:
        mjd, blank_mjd = _numbers(rows, _MJD)
        a = [_numbers(rows, c) for c in (_PMX_A, _PMY_A, _UT1_A)]
        b = [_numbers(rows, c) for c in (_PMX_B, _PMY_B, _UT1_B)]
    except ValueError:
        return None
    empty = a[0][1] & a[1][1] & a[2][1]
    n = int(np.argmax(empty)) if empty.any() else rows.shape[0]
    if blank_mjd.any() or not np.all(empty[n:]) or n < 2 or np.any(a[0][1][:n] | a[1][1][:n]
                                                                    | a[2][1][:n]):
        return None
    pmx, pmy, dut1 = (np.where(bb[1][:n], aa[0][:n], bb[0][:n]) for aa, bb in zip(a, b))
    mjd = mjd[:n]
    if not (np.all(np.isfinite(mjd)) and np.all(np.isfinite(pmx)) and np.all(np.isfinite(pmy))
            and np.all(np.isfinite(dut1)) and np.all(np.abs(dut1) < 1.0)
            and np.all(np.abs(pmx) <= 5.0) and np.all(np.abs(pmy) <= 5.0)
            and np.all(np.diff(mjd) > 0.0)):
        return None
    ut1_tai = dut1 - _tai_utc_s(mjd)
    if np.any(np.abs(np.diff(ut1_tai)) > 0.5 * np.maximum(np.diff(mjd), 1.0)):
        return None
    return IersTable(mjd_utc=mjd, ut1_tai_s=ut1_tai, xp_rad=pmx * ARCSEC, yp_rad=pmy * ARCSEC,
                     predicted=rows[:n, _UT1_FLAG] == ord("P"), source=source)


def parse_finals2000a(text: str | bytes, source: str) -> IersTable:
    """Parse the text of a finals2000A file (str, or ASCII bytes, which skips a decode of the
    4 MB file); ``source`` names it in messages and reports.

    Raises :class:`~fastplan_cli.errors.RequestError` listing every malformed line (file, line,
    column, field and what was expected).
    """
    table = _parse_vectorised(text, source)
    if table is not None:
        return table
    if isinstance(text, bytes):
        text = text.decode("ascii")
    problems: list[Problem] = []
    rows: list[tuple[float, float, float, float, bool]] = []
    empty_after: int | None = None  # line number of the first row without values

    def bad(lineno: int, cols: tuple[int, int] | int, field: str, message: str):
        col = (cols[0] if isinstance(cols, tuple) else cols) + 1
        problems.append(Problem(source, lineno, col, field, message))

    def number(line: str, lineno: int, cols: tuple[int, int], field: str, unit: str):
        raw = _field(line, cols)
        try:
            value = float(raw)
        except ValueError:
            bad(lineno, cols, field, f"'{raw}' is not a number; expected {unit} in columns "
                f"{cols[0] + 1}-{cols[1]} of the finals2000A format")
            return None
        if not math.isfinite(value):
            bad(lineno, cols, field, f"'{raw}' is not finite")
            return None
        return value

    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        mjd = number(line, lineno, _MJD, "MJD", "the MJD (e.g. 60000.00)")
        if mjd is None:
            continue
        a_raw = [_field(line, c) for c in (_PMX_A, _PMY_A, _UT1_A)]
        if not any(a_raw):
            if empty_after is None:
                empty_after = lineno
            continue
        if empty_after is not None:
            bad(lineno, _MJD, "MJD", f"values follow a row without values (line {empty_after}); "
                "a finals2000A file may only end with such rows")
            empty_after = None
        if len(line.rstrip()) < _UT1_A[1]:
            bad(lineno, len(line.rstrip()), "UT1-UTC",
                f"line is {len(line.rstrip())} characters long, too short for UT1-UTC in "
                f"columns {_UT1_A[0] + 1}-{_UT1_A[1]}; is this a finals2000A file?")
            continue
        values = []
        for name, a_cols, b_cols, unit in (("PM-x", _PMX_A, _PMX_B, "arcsec"),
                                           ("PM-y", _PMY_A, _PMY_B, "arcsec"),
                                           ("UT1-UTC", _UT1_A, _UT1_B, "s")):
            if _field(line, b_cols):
                values.append(number(line, lineno, b_cols, f"{name} (Bulletin B)", unit))
            else:
                values.append(number(line, lineno, a_cols, f"{name} (Bulletin A)", unit))
        if any(v is None for v in values):
            continue
        pmx, pmy, dut1 = values
        if abs(dut1) >= 1.0:
            bad(lineno, _UT1_A, "UT1-UTC", f"{dut1} s is outside (-1, 1) s")
            continue
        if abs(pmx) > 5.0 or abs(pmy) > 5.0:
            bad(lineno, _PMX_A, "PM-x", f"polar motion ({pmx}, {pmy}) arcsec is implausible")
            continue
        if rows and mjd <= rows[-1][0]:
            bad(lineno, _MJD, "MJD", f"{mjd} does not follow the previous row's {rows[-1][0]}; "
                "rows must be in increasing date order")
            continue
        flag = line[_UT1_FLAG] if len(line) > _UT1_FLAG else " "
        rows.append((mjd, pmx, pmy, dut1, flag == "P"))

    if not problems and len(rows) < 2:
        problems.append(Problem(source, 0, 0, "", f"found {len(rows)} rows with values; "
                                "need at least 2 to interpolate (is this a finals2000A file?)"))
    if problems:
        raise RequestError(problems)

    arr = np.array([r[:4] for r in rows], dtype=np.float64)
    mjd = arr[:, 0]
    ut1_tai = arr[:, 3] - _tai_utc_s(mjd)
    # UT1-TAI changes by a few ms per day; a jump of about 1 s is a leap second that ERFA's
    # table does not know (pyerfa older than the file), which would put UT1 off by 1 s.
    jumps = np.nonzero(np.abs(np.diff(ut1_tai)) > 0.5 * np.maximum(np.diff(mjd), 1.0))[0]
    if jumps.size:
        i = int(jumps[0])
        raise RequestError([Problem(
            source, 0, 0, "UT1-UTC",
            f"UT1-UTC jumps between MJD {mjd[i]:.2f} and {mjd[i + 1]:.2f} without a leap second "
            "in ERFA's table; update pyerfa (its leap-second table) or the file")])
    return IersTable(mjd_utc=mjd, ut1_tai_s=ut1_tai, xp_rad=arr[:, 1] * ARCSEC,
                     yp_rad=arr[:, 2] * ARCSEC,
                     predicted=np.array([r[4] for r in rows], dtype=bool), source=source)


# finals2000A.all from 1973 to a year ahead is about 3.5 MB.
MAX_TABLE_BYTES = 32 << 20


def load_finals2000a(path: str | Path) -> IersTable:
    """Read and parse a finals2000A file (see :func:`parse_finals2000a`)."""
    import hashlib

    from .. import files
    p = Path(path)
    try:
        data = files.read_regular(p, MAX_TABLE_BYTES, "an IERS table")
        text = data.decode("ascii", errors="strict")
    except files.Unreadable as exc:
        raise RequestError([Problem(str(p), 0, 0, "", f"cannot read the IERS file: {exc}")]) \
            from None
    except UnicodeDecodeError as exc:
        raise RequestError([Problem(str(p), 0, 0, "", f"not an ASCII text file ({exc.reason} "
                                    f"at byte {exc.start}); expected an IERS finals2000A "
                                    "file")]) from None
    except OSError as exc:
        raise RequestError([Problem(str(p), 0, 0, "", f"cannot read the IERS file: "
                                    f"{exc.strerror}")]) from None
    table = parse_finals2000a(text, str(p))
    # Plans record the file by name and content, not by the path as typed, so that the same
    # table gives the same bytes from any directory.
    return replace(table, source=f"{p.name} (sha256 {hashlib.sha256(data).hexdigest()[:16]})")


def bundled_astropy_table() -> IersTable | None:
    """The finals2000A.all shipped by the ``astropy-iers-data`` package, or None without it.

    Does not import astropy. The file is as fresh as the installed package: its predictions
    run about a year past the package's release.
    """
    path = _bundled_path()
    if path is None:
        return None
    return parse_finals2000a(path.read_bytes(), f"astropy-iers-data finals2000A.all ({path})")


def _bundled_path():
    try:
        from importlib.resources import files
        path = files("astropy_iers_data") / "data" / "finals2000A.all"
    except ModuleNotFoundError:
        return None
    return path if path.is_file() else None


_WINDOW_ROWS = 3   # rows parsed on either side of the day asked for


@dataclass(frozen=True, eq=False)
class RowsOnDemand:
    """A finals2000A file read only where it is asked: :meth:`orientation_at` parses the few
    rows around that day, giving the same values as the whole :class:`IersTable` (the same two
    rows, the same interpolation). The bundled finals2000A.all has 20 000 rows, 20 ms to parse
    whole on every start, of which a plan needs a handful. Anything unusual near the day (not
    one row a day, rows without values, the instant outside the file) is handed to the whole
    table, parsed once, so messages and errors are the whole table's."""

    data: bytes
    source: str
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def full(self) -> IersTable:
        table = self._cache.get("full")
        if table is None:
            table = self._cache["full"] = parse_finals2000a(self.data, self.source)
        return table

    def _width(self) -> int | None:
        if "width" not in self._cache:
            w = self.data.find(b"\n") + 1
            ok = w > _UT1_B[1] and len(self.data) % w == 0 and self.data[-1:] == b"\n"
            self._cache["width"] = w if ok else None
        return self._cache["width"]

    def _window(self, mjd: float) -> IersTable | None:
        w = self._width()
        if w is None or not math.isfinite(mjd):
            return None
        n = len(self.data) // w
        try:
            first = float(self.data[_MJD[0]:_MJD[1]])
        except ValueError:
            return None
        i = int(math.floor(mjd - first))
        lo, hi = i - _WINDOW_ROWS, i + _WINDOW_ROWS + 1
        if lo < 0 or hi > n:
            return None
        key = ("rows", lo)
        if key not in self._cache:
            table = _parse_vectorised(self.data[lo * w:hi * w], self.source)
            ok = (table is not None and table.mjd_utc.size == hi - lo
                  and np.all(np.diff(table.mjd_utc) == 1.0))
            self._cache[key] = table if ok else None
        table = self._cache[key]
        if table is None or not (table.mjd_utc[1] <= mjd < table.mjd_utc[-2]):
            return None
        return table

    def orientation_at(self, t_ns: int) -> EarthOrientation:
        """:meth:`IersTable.orientation_at`, from the rows around ``t_ns``."""
        table = self._window(unix_ns_to_mjd(t_ns))
        return (table if table is not None else self.full()).orientation_at(t_ns)


def bundled_astropy_rows() -> RowsOnDemand | None:
    """:func:`bundled_astropy_table`, read on demand (:class:`RowsOnDemand`)."""
    path = _bundled_path()
    if path is None:
        return None
    return RowsOnDemand(path.read_bytes(), f"astropy-iers-data finals2000A.all ({path})")
