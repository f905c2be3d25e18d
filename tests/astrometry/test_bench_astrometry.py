"""The benchmark script runs (its times are reported, not asserted)."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_astrometry.py"


def test_bench_quick_runs():
    out = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True,
                         text=True, timeout=120, check=True).stdout
    for label in ("fast path:", "atco13:", "ratio:", "max separation:"):
        assert label in out
