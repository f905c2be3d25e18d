"""Peak resident memory of a long plan, measured on a child process.

Plans a day of tracks (by default six 3-hour tracks of sources that transit near the zenith in
the middle of their track, with about 1.1 h between them, 23.7 h from the first switch to
the last termination, at 10 Hz: 854 503 samples per topic) with ``python -m fastplan_cli plan`` in a child process and reports the
peak resident memory of its whole process tree (a long plan computes its chunks in a second
process; see ``measure``), wall time, samples and file size. A single 24 h track is impossible (no source stays within the 40 deg zenith-angle limit
for a day), hence the several tracks. The planner generates and writes setpoints in chunks of
``planner.CHUNK_SAMPLES``, so the peak should not grow with the plan's length; the goal is below
500 MB.

A report, not a timed test: ``python scripts/memory_check.py [--tracks 6 --hours 3 --rate 10]``;
``--quick`` plans two 2-minute tracks at 1 Hz (used by the test suite).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LON_DEG = 106.856594
LAT_DEG = 25.652939
DAY_UNIX = 1797120000           # 2026-12-13T00:00:00Z
GOAL_MB = 500.0


def _lst_deg(unix_s: float) -> float:
    jd = 2440587.5 + unix_s / 86400.0
    return (280.46061837 + 360.98564736629 * (jd - 2451545.0) + LON_DEG) % 360.0


def _utc(unix_s: int) -> str:
    d, s = divmod(unix_s - DAY_UNIX, 86400)
    return f"2026-12-{13 + d:02d}T{s // 3600:02d}:{s // 60 % 60:02d}:{s % 60:02d}Z"


def request_text(tracks: int, track_s: int, gap_s: int, rate_hz: int) -> str:
    """Tracks of sources at the site's latitude, each transiting mid-track."""
    obs = []
    t = DAY_UNIX + 600
    for i in range(tracks):
        mid = t + track_s / 2
        ra = _lst_deg(mid)
        dec = LAT_DEG + (-1) ** i * 3.0
        obs.append(f"  - name: src{i}\n    mode: track\n"
                   f"    target: {{ra: {ra:.6f} deg, dec: {dec:.6f} deg}}\n"
                   f"    start: {_utc(t)}\n    duration: {track_s} s\n")
        t += track_s + gap_s
    return f"version: 1\nrate: {rate_hz} Hz\nobservations:\n" + "".join(obs)


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for tid in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{tid}/children") as f:
                    todo += [int(c) for c in f.read().split()]
        except OSError:
            pass
    return out


def _tree_kb(pid: int) -> tuple[int, int]:
    """Summed resident and proportional set sizes (KiB) of ``pid`` and its descendants now."""
    rss = pss = 0
    for p in _descendants(pid):
        try:
            with open(f"/proc/{p}/smaps_rollup") as f:
                for line in f:
                    if line.startswith("Rss:"):
                        rss += int(line.split()[1])
                    elif line.startswith("Pss:"):
                        pss += int(line.split()[1])
        except OSError:
            pass
    return rss, pss


def measure(tracks: int, track_s: int, gap_s: int, rate_hz: int, workdir: Path) -> dict:
    req = workdir / "long.yaml"
    out = workdir / "long.mcap"
    req.write_text(request_text(tracks, track_s, gap_s, rate_hz))
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "fastplan_cli", "plan", str(req), "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    tree_rss_kb, tree_pss_kb = 0, 0
    while proc.poll() is None:
        rss, pss = _tree_kb(proc.pid)
        tree_rss_kb, tree_pss_kb = max(tree_rss_kb, rss), max(tree_pss_kb, pss)
        time.sleep(0.02)
    stdout, stderr = proc.communicate()
    wall = time.monotonic() - t0
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    result = {
        "tracks": tracks, "track_s": track_s, "gap_s": gap_s, "rate_hz": rate_hz,
        "span_h": round((tracks * track_s + (tracks - 1) * gap_s) / 3600, 3),
        "exit_code": proc.returncode, "stderr": stderr.strip(),
        "wall_s": round(wall, 1),
        # Long plans run their chunk computation in a second process (mcap_io._in_child), so
        # the figure that counts is the whole process tree: the peak of the summed resident
        # sizes (sampled every 20 ms; pages the fork shares are counted twice, so this is an
        # upper bound), and of the summed proportional sizes (shared pages split). ru_maxrss
        # is the largest single process (KiB on Linux).
        "peak_rss_mb": round(max(tree_rss_kb, peak_kb, before) / 1024, 1),
        "peak_pss_mb": round(tree_pss_kb / 1024, 1) if tree_pss_kb else None,
        "largest_process_rss_mb": round(max(peak_kb, before) / 1024, 1),
        "file_mb": round(out.stat().st_size / 2**20, 1) if out.exists() else None,
    }
    result["below_goal"] = result["peak_rss_mb"] < GOAL_MB
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tracks", type=int, default=6)
    ap.add_argument("--hours", type=float, default=3.0, help="length of each track")
    ap.add_argument("--gap-hours", type=float, default=None,
                    help="gap between tracks (default: fill 24 h)")
    ap.add_argument("--rate", type=int, default=10, help="setpoint rate, Hz")
    ap.add_argument("--quick", action="store_true", help="two 2-minute tracks at 1 Hz")
    ap.add_argument("--keep", type=Path, default=None, help="directory to keep the files in")
    args = ap.parse_args(argv)
    if args.quick:
        tracks, track_s, gap_s, rate = 2, 120, 900, 1
    else:
        tracks, track_s, rate = args.tracks, round(args.hours * 3600), args.rate
        gap_s = round(args.gap_hours * 3600) if args.gap_hours is not None else \
            max(0, math.floor((86400 - 1200 - tracks * track_s) / max(1, tracks - 1)))
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        result = measure(tracks, track_s, gap_s, rate, args.keep)
    else:
        with tempfile.TemporaryDirectory() as d:
            result = measure(tracks, track_s, gap_s, rate, Path(d))
    print(json.dumps(result, indent=1))
    return 0 if result["exit_code"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
