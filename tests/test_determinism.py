"""Byte-identical plans across repeated runs and across PYTHONHASHSEED, TZ, locale and the
number of threads BLAS runs on (a machine's core count)."""

from __future__ import annotations

import locale
import os
import subprocess
import sys

import pytest

REQUEST = ("version: 1\nrate: 1 Hz\nobservations:\n"
           "  - name: crab\n    mode: track\n"
           "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
           "    start: 2026-12-13T16:00:00Z\n    duration: 2 min\n"
           "  - name: b0329\n    mode: track\n"
           "    target: {ra: \"03h32m59.37s\", dec: \"+54d34m43.6s\"}\n"
           "    start: 2026-12-13T16:20:00Z\n    duration: 2 min\n")


def _locales() -> list[str]:
    """C plus whatever other installed locales differ in decimal point and encoding."""
    out = ["C"]
    for name in ("de_DE.UTF-8", "fr_FR.UTF-8", "C.UTF-8", "en_US.UTF-8"):
        try:
            locale.setlocale(locale.LC_ALL, name)
        except locale.Error:
            continue
        finally:
            locale.setlocale(locale.LC_ALL, "C")
        out.append(name)
    return out


ENVIRONMENTS = [
    {"PYTHONHASHSEED": "0", "TZ": "UTC", "LC_ALL": "C", "OPENBLAS_NUM_THREADS": "1"},
    {"PYTHONHASHSEED": "1", "TZ": "Asia/Shanghai", "LC_ALL": _locales()[-1],
     "OPENBLAS_NUM_THREADS": "2"},
    {"PYTHONHASHSEED": "4242", "TZ": "America/New_York", "LC_ALL": _locales()[-1],
     "LANG": "tr_TR.UTF-8", "OPENBLAS_NUM_THREADS": "4"},
    {"PYTHONHASHSEED": "random", "TZ": "Pacific/Kiritimati", "LC_ALL": "C"},
]


def _plan(req, out, env_extra, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHASHSEED", "TZ", "LC_ALL",
                                                             "LANG", "LC_NUMERIC",
                                                             "OPENBLAS_NUM_THREADS",
                                                             "OMP_NUM_THREADS")}
    env.update(env_extra)
    r = subprocess.run([sys.executable, "-m", "fastplan_cli", "plan", str(req), "-o", str(out),
                        "-q"], env=env, cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out.read_bytes()


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    d = tmp_path_factory.mktemp("det")
    req = d / "r.yaml"
    req.write_text(REQUEST)
    return [_plan(req, d / f"p{i}.mcap", env, d if i % 2 else d.parent)
            for i, env in enumerate(ENVIRONMENTS)]


def test_repeated_runs_and_environments_give_identical_bytes(plans):
    assert len(plans[0]) > 10_000
    for i, data in enumerate(plans[1:], 1):
        assert data == plans[0], f"plan under {ENVIRONMENTS[i]} differs"


def test_in_process_run_matches_the_subprocess(plans, tmp_path):
    """The CLI in this process (other hash seed, other imports loaded) writes the same bytes."""
    from click.testing import CliRunner

    from fastplan_cli.cli import main
    req = tmp_path / "r.yaml"
    req.write_text(REQUEST)
    r = CliRunner().invoke(main, ["plan", str(req), "-o", str(tmp_path / "p.mcap"), "-q"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "p.mcap").read_bytes() == plans[0]
