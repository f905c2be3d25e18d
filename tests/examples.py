"""The bundled example requests, planned for tests once per run: at 1 Hz, with the golden
Earth-orientation excerpt (tests/golden/finals2000A-2026-12.txt, MJD 61360-61420, cut unchanged
from astropy-iers-data 0.2026.11.23's finals2000A.all), so that the plans do not depend on the
installed astropy-iers-data (each release revises the predictions, which moves the plans by
tens of microseconds)."""

from __future__ import annotations

import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REQUESTS = ROOT / "configs" / "requests"
GOLDEN = ROOT / "tests" / "golden"
GOLDEN_IERS = GOLDEN / "finals2000A-2026-12.txt"
EXAMPLES = sorted(p.stem for p in REQUESTS.glob("*.yaml"))
# Chained requests need their predecessor planned first, in the same directory.
CHAIN_NEEDS = {"night-2026-12-14": "night-2026-12-13"}


def plan_examples(where: Path):
    """A function ``name -> MCAP path`` that plans each example at most once into ``where``.
    ``where`` may be shared by the processes of one test run (pytest-xdist workers): each
    example is planned under a lock on ``NAME.lock`` there, and a plan already written (the
    writer renames a complete file into place) is used as it is."""
    import fcntl

    from fastplan_cli.app import run_plan

    done: dict = {}

    def get(name: str) -> Path:
        if name not in done:
            before = CHAIN_NEEDS.get(name)
            if before:
                get(before)
            out = where / f"{name}.mcap"
            with open(where / f"{name}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                if not out.exists():
                    shutil.copy(REQUESTS / f"{name}.yaml", where / f"{name}.yaml")
                    run_plan(where / f"{name}.yaml", out, None, 1, GOLDEN_IERS)
            done[name] = out
        return done[name]

    return get


def read_examples(plan):
    """A function ``name -> PlanData`` (tests/planio.py) over ``plan`` (see plan_examples)."""
    from planio import read_plan

    done: dict = {}

    def get(name: str):
        if name not in done:
            done[name] = read_plan(plan(name))
        return done[name]

    return get


# A short mixed request at 1 Hz for the reports (info, plot): an on/off, a park that stays
# parked until the next observation must leave, and a two-row map.
MIXED_REQUEST = """\
version: 1
rate: 1 Hz
observations:
  - name: onoff-src
    mode: onoff
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    off: {ra_offset: 30 arcmin, dec_offset: 0 arcmin}
    start: 2026-12-13T16:00:00Z
    on_time: 20 s
    off_time: 20 s
    cycles: 1
  - name: rest
    mode: park
  - name: map
    mode: otf
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:30:00Z
    scan: {direction: ra, speed: 30 arcsec/s, length: 3 arcmin, rows: 2, spacing: 1 arcmin,
           pattern: zigzag}
"""


def plan_mixed(where: Path) -> Path:
    """:data:`MIXED_REQUEST` planned into ``where`` (golden IERS excerpt)."""
    from fastplan_cli.app import run_plan

    request = where / "mixed.yaml"
    request.write_text(MIXED_REQUEST)
    out = where / "mixed.mcap"
    run_plan(request, out, None, None, GOLDEN_IERS)
    return out
