"""Resource caps and infeasible requests.

- A plan with more samples than ``resources.max_samples`` is refused with exit 2 before any
  large allocation, saying the size it would have had and how to raise the limit.
- Valid requests the telescope cannot carry out exit 1 with a message that says what would
  work: a target beyond the zenith-angle limit, too little time to switch, limits the config
  cannot meet.
- ``scripts/memory_check.py --quick`` runs (the full measurement is a report, not a test).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from fastplan_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
FAST = (ROOT / "configs" / "fast.yaml").read_text()


def track(name="crab", ra="05h34m31.94s", dec="+22d00m52.2s", start="2026-12-13T16:50:00Z",
          duration="2 min"):
    return (f"  - name: {name}\n    mode: track\n    target: {{ra: \"{ra}\", dec: \"{dec}\"}}\n"
            f"    start: {start}\n    duration: {duration}\n")


def request(tmp_path, *tracks, rate="1 Hz", config=None, extra=""):
    path = tmp_path / "r.yaml"
    path.write_text("version: 1\n" + (f"config: {config}\n" if config else "") + extra +
                    f"rate: {rate}\nobservations:\n" + "".join(tracks or (track(),)))
    return path


def config_copy(tmp_path, old, new, name="custom.yaml"):
    assert old in FAST, old
    path = tmp_path / name
    path.write_text(FAST.replace(old, new, 1))
    return path


def plan(req, out, *extra):
    return CliRunner().invoke(main, ["plan", str(req), "-o", str(out), *map(str, extra)])


def test_sample_cap_from_the_config(tmp_path):
    config_copy(tmp_path, "max_samples: 5000000", "max_samples: 50")
    req = request(tmp_path, config="custom.yaml")
    out = tmp_path / "p.mcap"
    r = plan(req, out)
    assert r.exit_code == 2, r.output
    m = re.fullmatch(rf"error: {re.escape(str(req))}: the plan would have (\d+) samples per "
                     r"topic, over the limit of 50; lower the rate or raise "
                     r"resources.max_samples in the config\n", r.stderr)
    assert m and int(m.group(1)) > 120, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["custom.yaml", "r.yaml"]
    # The same request within a raised limit plans.
    config_copy(tmp_path, "max_samples: 5000000", f"max_samples: {m.group(1)}")
    r = plan(req, out, "-q")
    assert r.exit_code == 0, r.output


def test_sample_cap_refuses_before_allocating(tmp_path):
    """1.5 h at 1000 Hz is 5.4 million samples per topic (gigabytes of setpoints, about 1.5 GB
    of MCAP): refused with the bundled cap, by a process that never grows large. (The child's
    own high-water mark, VmHWM: ru_maxrss would carry over the forking parent's across exec.)"""
    req = request(tmp_path, track(start="2026-12-13T16:00:00Z", duration="1.5 h"),
                  rate="1000 Hz")
    child = ("import json, resource, sys\n"
             "from click.testing import CliRunner\n"
             "from fastplan_cli.cli import main\n"
             "r = CliRunner().invoke(main, ['plan', sys.argv[1], '-o', sys.argv[2]])\n"
             "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
             "print(json.dumps({'exit': r.exit_code, 'stderr': r.stderr,\n"
             "                  'rss_kb': int(hwm[0].split()[1]) if hwm else\n"
             "                  resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))\n")
    p = subprocess.run([sys.executable, "-c", child, str(req), str(tmp_path / "p.mcap")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["exit"] == 2, r
    assert "samples per topic, over the limit of 5000000; lower the rate or raise " \
           "resources.max_samples in the config" in r["stderr"]
    n = int(re.search(r"would have (\d+) samples", r["stderr"]).group(1))
    assert n > 5_400_000
    # One (n, 3) float column of the refused plan alone would be 24 n bytes = 130 MB.
    assert r["rss_kb"] * 1024 < 300 * 2**20, f"peak RSS {r['rss_kb'] / 1024:.0f} MiB"
    assert not (tmp_path / "p.mcap").exists()


def test_the_cap_is_validated_in_the_config(tmp_path):
    cfg = config_copy(tmp_path, "max_samples: 5000000", "max_samples: -3")
    r = plan(request(tmp_path), tmp_path / "p.mcap", "--config", cfg)
    assert r.exit_code == 2 and "resources.max_samples" in r.stderr, r.stderr


# ------------------------------------------------------------------------------------------
# Infeasible: exit 1, saying what would work


def assert_infeasible(r, out):
    assert r.exit_code == 1, r.output
    assert r.stderr.startswith("error: infeasible: ") and len(r.stderr.splitlines()) == 1
    assert "Traceback" not in r.output and not out.exists()


def test_beyond_the_zenith_angle_limit(tmp_path):
    out = tmp_path / "p.mcap"
    r = plan(request(tmp_path, track(start="2026-12-13T08:00:00Z")), out)
    assert_infeasible(r, out)
    assert "beyond the 40 deg limit; that day (2026-12-13) it is within the limit from " in \
        r.stderr


def test_too_little_time_to_switch(tmp_path):
    # For a rigid cabin: what the command line says and does is the same for a shaped switch
    # (tests/test_stages.py, tests/test_vibration.py), whose search costs seconds more.
    rigid = "vibration: off\n"
    out = tmp_path / "p.mcap"
    r = plan(request(tmp_path, track(),
                     track("b0329", "03h32m59.37s", "+54d34m43.6s", "2026-12-13T16:52:05Z"),
                     extra=rigid), out)
    assert_infeasible(r, out)
    assert "observation 'b0329': the switch from 'crab' takes" in r.stderr
    assert "the earliest start that works is 2026-12-13T" in r.stderr
    # ... and it does work there.
    earliest = re.search(r"the earliest start that works is (\S+Z)", r.stderr).group(1)
    r = plan(request(tmp_path, track(),
                     track("b0329", "03h32m59.37s", "+54d34m43.6s", earliest), extra=rigid),
             out, "-q")
    assert r.exit_code == 0, r.output


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_limits_the_config_cannot_meet_cabin_tilt(tmp_path):
    """With the default optimal rule the rule's build refuses a tilt range it cannot balance
    in, naming the range; with the fraction rule the observation that leaves it is named.
    Either way the one line is all the user sees: no numpy warning from the poses without an
    equilibrium on the way (a warning raised here fails the test)."""
    cfg = config_copy(tmp_path, "max_tilt: 15 deg", "max_tilt: 1 deg")
    out = tmp_path / "p.mcap"
    r = plan(request(tmp_path), out, "--config", cfg)
    assert_infeasible(r, out)
    assert "pose rule 'optimal': no cabin tilt within 0.8 deg (the cabin's tilt range of 1 deg" \
        in r.stderr and "raise cabin.max_tilt" in r.stderr, r.stderr
    text = cfg.read_text().replace("\n  rule: optimal", "\n  rule: fraction", 1)
    assert text != cfg.read_text()
    cfg.write_text(text)
    r = plan(request(tmp_path), out, "--config", cfg)
    assert_infeasible(r, out)
    assert "observation 'crab'" in r.stderr and "cabin tilt" in r.stderr
    assert "beyond its range of 1 deg" in r.stderr


def test_limits_the_config_cannot_meet_feed_speed(tmp_path):
    cfg = config_copy(tmp_path, "observe:      {speed: 50 mm/s", "observe:      {speed: 1 mm/s")
    out = tmp_path / "p.mcap"
    r = plan(request(tmp_path), out, "--config", cfg)
    assert_infeasible(r, out)
    assert "'crab'" in r.stderr and "feed" in r.stderr and "1 mm/s" in r.stderr


def test_limits_the_config_cannot_meet_ab_rate(tmp_path):
    cfg = config_copy(tmp_path, "rate: 1.0 deg/s", "rate: 0.0001 deg/s")
    out = tmp_path / "p.mcap"
    r = plan(request(tmp_path), out, "--config", cfg)
    assert_infeasible(r, out)


# ------------------------------------------------------------------------------------------
# The memory report


@pytest.mark.bench
def test_memory_check_quick():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "memory_check.py"), "--quick"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    result = json.loads(r.stdout)
    assert result["exit_code"] == 0 and result["peak_rss_mb"] > 10
    assert result["below_goal"]
