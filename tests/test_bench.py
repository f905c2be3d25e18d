"""scripts/bench.py --quick runs every benchmark at tiny sizes and prints its table. Proves the
benchmarks still work; asserts nothing about times (benchmarks report, they are not tests)."""

from __future__ import annotations

import pytest
import json
import subprocess
import sys
from pathlib import Path

pytestmark = pytest.mark.bench

ROOT = Path(__file__).resolve().parents[1]


def test_bench_quick_runs_every_measurement(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench.py"), "--quick", "--json",
                        str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    for row in ("e2e: plan / floor", "e2e-otf: plan / floor", "astrometry: atco13 / fast path",
                "cold start: plan / bare imports", "cold start: plan / floor (bare + writer alone)",
                "memory: peak RSS", "writer settings",
                "read: info / floor", "read: diff / floor", "read: plot / floor",
                "validate: crab-track", "validate: onoff of 3 cycles"):
        assert row in r.stdout, row
    results = json.loads(out.read_text())
    assert set(results) == {"e2e", "e2e-otf", "astrometry", "cold", "memory", "writer", "read",
                            "validate"}
    assert len(results["validate"]["long"]) == 2
    assert results["read"]["samples"] > 0 and results["read"]["info"]["ratio"] > 0
    assert results["e2e"]["samples"] > 0 and results["e2e"]["messages"] > 0
    assert results["e2e-otf"]["maps"] >= 1
    assert {w["compression"] for w in results["writer"]} == {"none", "lz4", "zstd"}
