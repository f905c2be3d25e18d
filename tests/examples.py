"""The bundled example requests, planned for tests once per run: at 1 Hz, with the golden
Earth-orientation excerpt (tests/golden/finals2000A-2026-12.txt, MJD 61360-61420, cut unchanged
from astropy-iers-data 0.2026.11.23's finals2000A.all), so that the plans do not depend on the
installed astropy-iers-data (each release revises the predictions, which moves the plans by
tens of microseconds).

Each example is planned once per test run, by whichever pytest-xdist worker asks first, into a
directory the workers share (:class:`Examples`). The worker that plans it keeps the planner's
own result as well, so that tests of the plan in memory (segments, setpoints at any instant)
and tests of the written file share one planning: the tests that use the examples are one xdist
group (``GROUP``, tests/conftest.py), run by one worker."""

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
# The pytest-xdist group of every test that uses the examples' plans (tests/conftest.py).
GROUP = "examples"


def once(where: Path, name: str, make) -> Path:
    """``where / name``, made by ``make(path)`` unless it is there already. ``where`` may be
    shared by the processes of one test run (pytest-xdist workers): the file is made under a
    lock on ``name.lock`` there, and one already written (fastplan's writer renames a complete
    file into place) is used as it is."""
    import fcntl

    out = where / name
    with open(where / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not out.exists():
            make(out)
    return out


def _run_plan_keeping(request: Path, out: Path, rate_hz, iers):
    """``app.run_plan`` (the plan as ``fastplan plan`` writes it), returning what its
    ``planner.build_plan`` returned: (plan, resolved)."""
    from fastplan_cli.app import run_plan
    from fastplan_cli.plan import planner

    real, kept = planner.build_plan, []

    def keep(*args, **kwargs):
        kept.append(real(*args, **kwargs))
        return kept[-1]

    planner.build_plan = keep
    try:
        run_plan(request, out, None, rate_hz, iers)
    finally:
        planner.build_plan = real
    (built,) = kept
    return built


class Examples:
    """The bundled examples planned into ``where`` (see the module docstring): ``path(name)``
    the MCAP file, ``built(name)`` the planner's (plan, resolved) of it."""

    def __init__(self, where: Path):
        self.where = where
        self._paths: dict = {}
        self._built: dict = {}

    def path(self, name: str) -> Path:
        if name not in self._paths:
            before = CHAIN_NEEDS.get(name)
            if before:
                self.path(before)

            def make(out):
                shutil.copy(REQUESTS / f"{name}.yaml", self.where / f"{name}.yaml")
                self._built[name] = _run_plan_keeping(self.where / f"{name}.yaml", out, 1,
                                                      GOLDEN_IERS)

            self._paths[name] = once(self.where, f"{name}.mcap", make)
        return self._paths[name]

    def built(self, name: str):
        self.path(name)
        if name not in self._built:
            # Planned by another process of this run: plan it here too, as run_plan did.
            from fastplan_cli.input.request import read_request
            from fastplan_cli.plan import planner
            self._built[name] = planner.build_plan(
                read_request(self.where / f"{name}.yaml"),
                planner.Options(rate_hz=1, iers=GOLDEN_IERS))
        return self._built[name]


def read_examples(plan):
    """A function ``name -> PlanData`` (tests/planio.py) over ``plan`` (``Examples.path``)."""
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
    """:data:`MIXED_REQUEST` planned into ``where`` (golden IERS excerpt), once per test run
    if ``where`` is shared (:func:`once`)."""
    from fastplan_cli.app import run_plan

    def make(out):
        request = where / "mixed.yaml"
        request.write_text(MIXED_REQUEST)
        run_plan(request, out, None, None, GOLDEN_IERS)

    return once(where, "mixed.mcap", make)
