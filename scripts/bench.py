"""Benchmarks of issue 9 (performance): each measurement beside its target, in one table.

1. End to end: ``fastplan plan`` of a generated 12-hour night of tracks (30-60 min each, sources
   picked with ``astrometry.windows_within`` so that each stays within the zenith-angle limit,
   switches between them) at 10 Hz, against the floor: the mcap writer alone (``Writer.
   add_message`` with the same settings as ``mcap_io.PlanWriter``) writing the same message
   bytes, read back from the plan. Target: at most 2.0 x the floor. Also setpoints per second.
   ``e2e-otf``: the same night with every third observation a MultiBeamOTF map (8 rows).
2. Astrometry: ``scripts/bench_astrometry.py`` (fast path against ``erfa.atco13`` per sample).
   Target: at least 50 x faster, within 0.05 arcsec.
3. Cold start: ``fastplan plan`` of a 1-minute track, process start to exit, against a bare
   ``python -c "import numpy, erfa, mcap, yaml, click"``. Target: at most 2 x. Also the
   writer's own share (importing ``mcap.writer``, writing the plan's messages) and the rest,
   and the plan against the floor of issue 20, the bare imports plus the writer alone
   (a process that imports those and ``mcap.writer`` and writes the plan's messages with
   mcap's ``Writer``). Target: at most 1.5 x.
4. Memory: ``scripts/memory_check.py``: peak RSS of a 24-hour plan at 10 Hz, summed over its
   two processes (long plans compute chunks in a second one). Target < 500 MB.
6. Reading: ``fastplan info``, ``diff`` (the plan and a copy) and ``plot`` of a day of tracks at
   10 Hz, each against the floor of the mcap package's reader alone iterating the same
   file's messages (two files for diff), side by side. Targets: peak RSS < 300 MB, time <=
   1.5 x the floor. ``--read-plan`` reuses a plan; ``--read-baseline DIR`` also runs the
   commands with another checkout's code (before/after).
7. Validate: ``fastplan validate`` of every bundled example (process start to exit, with the
   pose rule cached), of an on/off of many cycles and of a Dec zigzag of many rows (generated
   from the bundled onoff and otf-dec). Targets: every example <= 1 s; the long requests
   under 30 s (issue 20).
5. Writer settings: time and size of the night's messages written with no compression, lz4 and
   zstd at several chunk sizes (the writer alone), and the time to read them back.

Times are medians of repeats, and each ratio is measured side by side (interleaved) in one run,
because the machine is shared. A report, not a timed test: ``--quick`` runs every measurement
at tiny sizes (CI runs it to prove the benchmarks still work and asserts nothing about times).

    python scripts/bench.py                 # full: about 10 minutes on 2 cores
    python scripts/bench.py --quick         # seconds
    python scripts/bench.py --only e2e,cold --repeats 5
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from fastplan_cli.sky import astrometry as A  # noqa: E402
from fastplan_cli.units import NS, utc  # noqa: E402

SITE = A.Site(math.radians(106.856594), math.radians(25.652939), 1110.0)   # configs/fast.yaml
ATMOSPHERE = A.Atmosphere(887.0, 8.0, 0.8)
NIGHT_START_NS = (1797120000 + 10 * 3600 + 1800) * NS     # 2026-12-13T10:30:00Z
ZA_MARGIN_DEG = 1.5      # start/termination segments run a little beyond the track itself
BARE = "import numpy, erfa, mcap, yaml, click"

# (name, ICRS ra deg, dec deg): radio sources and fields across the sky FAST sees.
SOURCES = [
    ("cas-a", 350.850, 58.815), ("m31", 10.685, 41.269), ("3c48", 24.422, 33.160),
    ("ngc1275", 49.951, 41.512), ("b0329p54", 53.247, 54.579), ("3c123", 69.268, 29.671),
    ("crab", 83.633, 22.015), ("3c147", 85.650, 49.852), ("orion", 83.822, -5.391),
    ("3c161", 96.792, -5.885), ("b0809p74", 123.750, 74.480), ("3c196", 123.400, 48.217),
    ("m81", 148.888, 69.065), ("3c236", 151.507, 34.903), ("3c273", 187.278, 2.052),
    ("m87", 187.706, 12.391), ("3c286", 202.784, 30.509), ("ngc5055", 198.955, 42.029),
    ("3c295", 212.836, 52.203), ("b1508p55", 227.370, 55.530), ("3c345", 250.745, 39.810),
    ("b1937p21", 294.910, 21.583), ("cyg-a", 299.868, 40.734), ("dr21", 309.750, 42.330),
    ("3c433", 320.937, 25.070), ("b2021p51", 305.380, 51.910), ("3c446", 336.447, -4.950),
    ("3c454.3", 343.491, 16.148), ("ngc7331", 339.267, 34.416),
]


def _target(ra_deg, dec_deg):
    return A.Target(math.radians(ra_deg), math.radians(dec_deg))


def _pointing(ra_deg, dec_deg, t_ns, eop):
    az, zd = A.observed(_target(ra_deg, dec_deg), np.array([t_ns]), SITE, eop, ATMOSPHERE)
    return A.direction(az, zd)[:, 0]


OTF_ROWS, OTF_ROW_ARCMIN, OTF_SPEED = 8, 60.0, 15.0     # MultiBeamOTF maps in the night
OTF_ROW_GAP_S = 40        # a rough allowance for the turn between rows, to pick the window


def _schedule(hours, start_ns, track_min, gap_s, max_za_deg, otf_every, delays):
    """The night's observations: (mode, name, ra, dec, start_ns, duration_ns)."""
    eop = A.EarthOrientation.zero()
    end_ns = start_ns + int(round(hours * 3600)) * NS
    limit = math.radians(max_za_deg - ZA_MARGIN_DEG)
    windows = {name: A.windows_within(_target(ra, dec), start_ns, end_ns, SITE, eop, ATMOSPHERE,
                                      limit) for name, ra, dec in SOURCES}
    lengths = np.linspace(track_min[0], track_min[1], 7)
    otf_ns = int(OTF_ROWS * (OTF_ROW_ARCMIN * 60 / OTF_SPEED + OTF_ROW_GAP_S)) * NS
    obs, used, t, prev = [], set(), start_ns, np.array([0.0, 0.0, 1.0])
    while True:
        t += delays.get(len(obs), 0) * NS
        otf = otf_every > 0 and len(obs) % otf_every == otf_every - 1
        dur = otf_ns if otf else int(round(lengths[len(obs) % lengths.size] * 60)) * NS
        if t + dur > end_ns:
            dur = (end_ns - t) // NS * NS
            if otf or dur < min(track_min[0] * 60 * NS, end_ns - start_ns):
                break
        best = None
        for name, ra, dec in SOURCES:
            if name in used or not any(a <= t and t + dur <= b for a, b in windows[name]):
                continue
            sep = float(np.arccos(np.clip(_pointing(ra, dec, t, eop) @ prev, -1.0, 1.0)))
            if best is None or sep < best[0]:
                best = (sep, name, ra, dec)
        if best is None:
            t += 600 * NS
            continue
        _, name, ra, dec = best
        used.add(name)
        obs.append(("otf" if otf else "track", name, ra, dec, t, dur))
        prev = _pointing(ra, dec, t + dur, eop)
        t += dur + gap_s * NS
    return obs


def _yaml(obs, rate_hz) -> str:
    lines = ["version: 1", "config: fast", f"rate: {rate_hz:g} Hz",
             "atmosphere: {pressure: 887 hPa, temperature: 8 degC, humidity: 0.8}",
             "start_from: park", "observations:"]
    for mode, name, ra, dec, t, dur in obs:
        lines += [f"  - name: {name}", f"    mode: {'MultiBeamOTF' if mode == 'otf' else 'track'}",
                  f"    target: {{ra: {ra} deg, dec: {dec} deg}}", f"    start: {utc(t)}"]
        if mode == "otf":
            lines += [f"    scan: {{direction: ra, speed: {OTF_SPEED:g} arcsec/s, length: "
                      f"{OTF_ROW_ARCMIN:g} arcmin, rows: {OTF_ROWS}, spacing: 21.66 arcmin, "
                      "pattern: zigzag}"]
        else:
            lines += [f"    duration: {dur // NS} s"]
    lines += ["  - name: park", "    mode: park"]
    return "\n".join(lines) + "\n"


def night_request(hours: float = 12.0, rate_hz: float = 10, start_ns: int = NIGHT_START_NS,
                  track_min: tuple[float, float] = (30.0, 60.0), gap_s: int = 420,
                  max_za_deg: float = 40.0, otf_every: int = 3) -> tuple[str, dict]:
    """A night of observations as request YAML, and a summary (counts of tracks and maps).

    Tracks last 30-60 min (cycling through ``track_min``); every ``otf_every``-th observation
    is a MultiBeamOTF map instead (0: none). Each next observation is the source, not yet
    observed, whose window within ``max_za_deg - ZA_MARGIN_DEG`` (astrometry.windows_within)
    covers it and which is nearest on the sky to where the previous one ended, ``gap_s``
    later. When no source fits the feed waits 10 minutes (a hold). A switch that needs more
    than the gap delays that observation (the planner says by how much) and the rest of the
    night is picked again. Starts from and ends at the park position."""
    from fastplan_cli.plan import planner
    from fastplan_cli.errors import InfeasibleError
    from fastplan_cli.input.request import parse_request
    delays: dict[int, int] = {}
    for _ in range(40):
        obs = _schedule(hours, start_ns, track_min, gap_s, max_za_deg, otf_every, delays)
        text = _yaml(obs, rate_hz)
        try:
            planner.build_plan(parse_request(text.encode(), "night.yaml"))
        except InfeasibleError as exc:
            names = [o[1] for o in obs]
            if exc.quantity != "time" or exc.observation not in names:
                raise
            i = names.index(exc.observation)
            delays[i] = delays.get(i, 0) + int(math.ceil(exc.limit - exc.value)) + 60
            continue
        return text, {"tracks": sum(o[0] == "track" for o in obs),
                      "maps": sum(o[0] == "otf" for o in obs)}
    raise RuntimeError("could not schedule the night")


def track_request(minutes: float = 1.0, rate_hz: float = 10) -> str:
    return ("version: 1\nconfig: fast\n" f"rate: {rate_hz:g} Hz\n"
            "observations:\n  - name: crab\n    mode: track\n"
            "    target: {ra: 83.633 deg, dec: 22.015 deg}\n"
            "    start: 2026-12-13T17:00:00Z\n" f"    duration: {minutes * 60:g} s\n")


# --------------------------------------------------------------------------------------------
# Helpers


def _fastplan() -> list[str]:
    exe = Path(sys.executable).with_name("fastplan")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "fastplan_cli"]


def _run(cmd: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return wall


def _median(xs):
    return statistics.median(xs)


def plan_messages(path: Path, batch: int = 50_000):
    """The messages of an MCAP file in file order, in lists of ``(channel_id, log_time,
    publish_time, data)``, parsed straight from its chunks; and its summary."""
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)

    def gen():
        from fastplan_cli.output import mcap_read as R
        out = []
        with open(path, "rb") as f:
            for c in chunks:
                body = R.read_record_at(f, c.chunk_start_offset + c.chunk_length,
                                        c.chunk_start_offset, c.chunk_length, R.CHUNK)
                for op, rec in R.inner_records(R.chunk_records(body)):
                    if op == R.MESSAGE:
                        cid, _seq, log_time, publish_time = R._MSG.unpack_from(rec, 0)
                        out.append((cid, log_time, publish_time, bytes(rec[22:])))
                        if len(out) == batch:
                            yield out
                            out = []
        if out:
            yield out
    return summary, gen


def floor_write(path: Path, out: Path, compression: str = "zstd",
                chunk_size: int | None = None, limit: int | None = None) -> dict:
    """Time the mcap writer alone (``Writer.add_message`` per message) writing the messages of
    ``path`` with its schemas and channels, to ``out``; only the writer's calls are timed
    (reading the source file is not). Settings default to ``mcap_io.PlanWriter``'s."""
    from mcap.writer import CompressionType, Writer

    from fastplan_cli.output import mcap_io
    summary, batches = plan_messages(path)
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[compression]
    elapsed, count = 0.0, 0
    with open(out, "wb") as stream:
        t0 = time.perf_counter()
        w = Writer(stream, chunk_size=chunk_size or mcap_io.CHUNK_SIZE, compression=comp)
        w.start(profile="", library=mcap_io.LIBRARY)
        chan = {}
        for cid, ch in sorted(summary.channels.items()):
            s = summary.schemas[ch.schema_id]
            sid = w.register_schema(name=s.name, encoding=s.encoding, data=s.data)
            chan[cid] = w.register_channel(topic=ch.topic, message_encoding=ch.message_encoding,
                                           schema_id=sid)
        elapsed += time.perf_counter() - t0
        for msgs in batches():
            if limit is not None:
                msgs = msgs[:limit - count]
            t0 = time.perf_counter()
            add = w.add_message
            for cid, lt, pt, data in msgs:
                add(chan[cid], lt, data, pt)
            elapsed += time.perf_counter() - t0
            count += len(msgs)
            if limit is not None and count >= limit:
                break
        t0 = time.perf_counter()
        w.finish()
        stream.flush()
        os.fsync(stream.fileno())
        elapsed += time.perf_counter() - t0
    return {"seconds": elapsed, "messages": count, "bytes": out.stat().st_size}


def _samples(path: Path) -> int:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    feed = next(c for c, ch in s.channels.items() if ch.topic == "/feed")
    return int(s.statistics.channel_message_counts[feed])


# --------------------------------------------------------------------------------------------
# The five measurements


def bench_e2e(work: Path, hours: float, rate_hz: float, repeats: int, otf_every: int,
              track_min: tuple[float, float] = (30.0, 60.0)) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    text, counts = night_request(hours, rate_hz, track_min=track_min, otf_every=otf_every)
    req = work / "night.yaml"
    req.write_text(text)
    out = work / "night.mcap"
    plan_s, floor_s = [], []
    floor = {}
    for _ in range(repeats):
        plan_s.append(_run(_fastplan() + ["plan", str(req), "-o", str(out), "-q"]))
        floor = floor_write(out, work / "floor.mcap")
        floor_s.append(floor["seconds"])
    n = _samples(out)
    ratio = [p / f for p, f in zip(plan_s, floor_s)]
    return {**counts, "hours": hours, "rate_hz": rate_hz, "samples": n,
            "messages": floor["messages"], "file_mb": out.stat().st_size / 2**20,
            "plan_s": _median(plan_s), "floor_s": _median(floor_s), "ratio": _median(ratio),
            "us_per_message_floor": _median(floor_s) / floor["messages"] * 1e6,
            "setpoints_per_s": n / _median(plan_s), "plan": out}


def bench_astrometry(quick: bool) -> dict:
    cmd = [sys.executable, str(HERE / "bench_astrometry.py")] + (["--quick"] if quick else [])
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    out = {}
    for line in r.stdout.splitlines():
        if line.startswith("ratio:"):
            out["ratio"] = float(line.split()[1])
        elif line.startswith("max separation:"):
            out["sep_arcsec"] = float(line.split()[2])
        elif line.startswith("fast path:"):
            out["fast_us"] = float(line.split()[2])
        elif line.startswith("atco13:"):
            out["atco13_us"] = float(line.split()[1])
    return out


def _bytecode_env(work: Path) -> dict:
    """The environment with bytecode kept, as an installed package has it: this environment
    sets PYTHONDONTWRITEBYTECODE, which would recompile fastplan's own modules on every start
    (0.15 s of a validate; site-packages have theirs), so the bytecode goes to a temporary
    PYTHONPYCACHEPREFIX, filled by each command's first, untimed run."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(work / "pycache")
    return env


def bench_cold(work: Path, repeats: int) -> dict:
    """Both commands with compiled bytecode (:func:`_bytecode_env`)."""
    req = work / "minute.yaml"
    req.write_text(track_request(1.0, 10))
    out = work / "minute.mcap"
    env = _bytecode_env(work)
    plan = _fastplan() + ["plan", str(req), "-o", str(out), "-q"]
    bare = [sys.executable, "-c", BARE]
    bare_writer = [sys.executable, "-c", BARE + ", mcap.writer"]
    _run(plan, env)
    _run(bare, env)
    _run(bare_writer, env)
    plan_s, bare_s, import_writer_s, write_s = [], [], [], []
    for _ in range(repeats):
        bare_s.append(_run(bare, env))
        plan_s.append(_run(plan, env))
        import_writer_s.append(_run(bare_writer, env) - bare_s[-1])
        write_s.append(floor_write(out, work / "minute-floor.mcap")["seconds"])
    ratio = [p / b for p, b in zip(plan_s, bare_s)]
    # What the writer alone costs on top of the bare imports: importing mcap.writer (which
    # pulls in zstandard, lz4 and importlib.metadata) and writing this plan's messages.
    writer = [i + w for i, w in zip(import_writer_s, write_s)]
    floor = [b + w for b, w in zip(bare_s, writer)]
    return {"plan_s": _median(plan_s), "bare_s": _median(bare_s), "ratio": _median(ratio),
            "writer_s": _median(writer), "floor_s": _median(floor),
            "floor_plan_ratio": _median([p / f for p, f in zip(plan_s, floor)]),
            "messages": floor_write(out, work / "m.mcap")["messages"],
            "own_s": _median([p - b - w for p, b, w in zip(plan_s, bare_s, writer)]),
            "floor_ratio": _median([(b + w) / b for b, w in zip(bare_s, writer)])}


def bench_validate(work: Path, repeats: int, quick: bool) -> dict:
    """Median wall time of ``fastplan validate`` per bundled example (quick: crab-track only),
    and of the long requests (quick: 3 cycles, 4 rows), after one untimed run of each (which
    builds the pose rule's cache, in a directory of its own, and the bytecode:
    :func:`_bytecode_env`)."""
    env = dict(_bytecode_env(work), FASTPLAN_CACHE_DIR=str(work / "rule-cache"))
    reqs = ROOT / "configs" / "requests"
    names = ["crab-track"] if quick else sorted(p.stem for p in reqs.glob("*.yaml"))
    files = {n: reqs / f"{n}.yaml" for n in names}
    cycles, rows = (3, 4) if quick else (60, 20)
    text = (reqs / "onoff.yaml").read_text()
    long_onoff = work / "onoff-many.yaml"
    long_onoff.write_text(text.replace("cycles: 2", f"cycles: {cycles}")
                          .replace("on_time: 60 s", "on_time: 30 s")
                          .replace("off_time: 60 s", "off_time: 30 s"))
    text = (reqs / "otf-dec.yaml").read_text()
    long_map = work / "dec-zigzag.yaml"
    long_map.write_text(text.replace("rows: 3, spacing: 3 arcmin, pattern: raster",
                                     f"rows: {rows}, spacing: 3 arcmin, pattern: zigzag"))
    files[f"onoff of {cycles} cycles (30 s on, 30 s off)"] = long_onoff
    files[f"Dec zigzag of {rows} rows"] = long_map
    out = {}
    plans = work / "plans"      # the plans that start_from: {plan: ...} names
    plans.mkdir(exist_ok=True)
    for path in files.values():
        if "start_from: {plan:" not in path.read_text():
            _run(_fastplan() + ["plan", str(path), "-o", str(plans / f"{path.stem}.mcap"),
                                "-q", "--rate-hz", "1"], env)
    for name, path in files.items():
        cmd = _fastplan() + ["validate", str(path), "-q", "--plans-dir", str(plans)]
        _run(cmd, env)
        out[name] = _median([_run(cmd, env) for _ in range(repeats)])
    return {"examples": {n: out[n] for n in names},
            "long": {n: v for n, v in out.items() if n not in names}}


def bench_memory(quick: bool) -> dict:
    cmd = [sys.executable, str(HERE / "memory_check.py")] + (["--quick"] if quick else [])
    r = subprocess.run(cmd, capture_output=True, text=True)
    return json.loads(r.stdout)


FLOOR_READ = ("import sys\nfrom mcap.reader import make_reader\nn = 0\n"
              "for p in sys.argv[1:]:\n    with open(p, 'rb') as f:\n"
              "        for _ in make_reader(f).iter_messages(log_time_order=False):\n"
              "            n += 1\n")


def _measured(cmd: list[str], env: dict | None = None) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MB, summed over the process tree, sampled
    every 20 ms) of a command."""
    sys.path.insert(0, str(HERE))
    from memory_check import _tree_kb
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_kb(proc.pid)[0])
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode()
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {err.strip()}")
    return wall, peak / 1024


def read_plan_for_bench(work: Path, quick: bool) -> Path:
    """The plan the read benchmark reads: a day of tracks at 10 Hz (memory_check's request;
    planning it takes about 10 minutes on 2 cores), or a 2-minute track at 1 Hz with
    ``quick``."""
    sys.path.insert(0, str(HERE))
    from memory_check import request_text
    req = work / "day.yaml"
    req.write_text(request_text(2, 120, 120, 1) if quick else request_text(6, 3 * 3600, 4080, 10))
    out = work / "day.mcap"
    _run(_fastplan() + ["plan", str(req), "-o", str(out), "-q"])
    return out


def bench_read(work: Path, plan: Path, repeats: int, baseline: Path | None = None) -> dict:
    """``info``, ``diff`` (of the plan and a copy) and ``plot`` of ``plan`` against the floor:
    the mcap package's reader alone iterating the file's messages (two files for diff).
    Interleaved repeats (one floor run per repeat serves info and plot); medians of time and
    of peak RSS. With ``baseline`` (a directory
    holding another fastplan_cli, e.g. an older checkout) each command is also run with that
    code, for before/after."""
    import shutil
    copy = work / "copy.mcap"
    shutil.copyfile(plan, copy)
    fig = work / "fig.png"
    fast = [sys.executable, "-m", "fastplan_cli"]
    cmds = {"info": (fast + ["info", str(plan), "--json"], [plan]),
            "diff": (fast + ["diff", str(plan), str(copy)], [plan, copy]),
            "plot": (fast + ["plot", str(plan), "-o", str(fig)], [plan])}
    runs: dict = {}
    for _ in range(repeats):
        floors = {}        # info and plot read the same file: one floor run serves both
        for name, (cmd, files) in cmds.items():
            if len(files) not in floors:
                floor = [sys.executable, "-c", FLOOR_READ] + [str(f) for f in files]
                floors[len(files)] = _measured(floor)
            runs.setdefault(f"{name}-floor", []).append(floors[len(files)])
            runs.setdefault(name, []).append(_measured(cmd))
            if baseline is not None:
                env = {**os.environ, "PYTHONPATH": str(baseline)}
                runs.setdefault(f"{name}-baseline", []).append(_measured(cmd, env))
    out = {"samples": _samples(plan), "file_mb": plan.stat().st_size / 2**20}
    for key, xs in runs.items():
        out[key] = {"s": _median([x[0] for x in xs]), "mb": _median([x[1] for x in xs])}
    for name in cmds:
        out[name]["ratio"] = _median([a[0] / f[0] for a, f in zip(runs[name],
                                                                   runs[f"{name}-floor"])])
    return out


WRITER_MESSAGES = 400_000     # about a fifth of the night: 2.6 hours of setpoints


def bench_writer(work: Path, plan: Path, repeats: int, limit: int | None) -> list[dict]:
    """Each compression and chunk size writing the same messages (the first ``limit``), and
    the time to read them back (decompress and split the records: the part that depends on
    the settings)."""
    rows = []
    settings = [("none", 1 << 20), ("lz4", 1 << 20), ("zstd", 256 << 10), ("zstd", 1 << 20),
                ("zstd", 4 << 20), ("zstd", 16 << 20), ("lz4", 4 << 20)]
    for comp, size in settings:
        times, read_times, res = [], [], {}
        out = work / f"w-{comp}-{size}.mcap"
        for _ in range(repeats):
            res = floor_write(plan, out, comp, size, limit)
            times.append(res["seconds"])
            t0 = time.perf_counter()
            _, batches = plan_messages(out)
            for _b in batches():
                pass
            read_times.append(time.perf_counter() - t0)
        rows.append({"compression": comp, "chunk_kib": size >> 10, "messages": res["messages"],
                     "write_s": _median(times), "read_s": _median(read_times),
                     "mb": res["bytes"] / 2**20})
        out.unlink()
    return rows


# --------------------------------------------------------------------------------------------
# Report


def _read_rows(r: dict) -> list:
    rows = []
    for name in ("info", "diff", "plot"):
        e, f = r[name], r[f"{name}-floor"]
        what = "two files" if name == "diff" else "the file"
        rows += [(f"read: {name} of {r['samples']} samples ({r['file_mb']:.0f} MB)",
                  f"{e['s']:.1f} s, {e['mb']:.0f} MB", "< 300 MB",
                  "yes" if e["mb"] < 300 else "NO"),
                 (f"read: floor (mcap reader alone, {what})", f"{f['s']:.1f} s, "
                  f"{f['mb']:.0f} MB", "", ""),
                 (f"read: {name} / floor", f"{e['ratio']:.2f} x", "<= 1.5 x",
                  "yes" if e["ratio"] <= 1.5 else "NO")]
        if f"{name}-baseline" in r:
            b = r[f"{name}-baseline"]
            rows.append((f"read: {name} with the baseline code", f"{b['s']:.1f} s, "
                         f"{b['mb']:.0f} MB", "", ""))
    return rows


def _table(rows):
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()
                     for r in rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes, one repeat (for CI)")
    ap.add_argument("--only", default="e2e,e2e-otf,astrometry,cold,memory,writer,read,validate",
                    help="comma-separated subset of e2e (tracks), e2e-otf (tracks and OTF "
                    "maps), astrometry, cold, memory, writer, read, validate")
    ap.add_argument("--read-plan", type=Path, default=None, help="the plan that read reads "
                    "(default: plan a day of tracks at 10 Hz, about 10 minutes)")
    ap.add_argument("--read-baseline", type=Path, default=None, help="a directory holding "
                    "another fastplan_cli (an older checkout): read also runs it, for "
                    "before/after")
    ap.add_argument("--hours", type=float, default=None, help="length of the night (12)")
    ap.add_argument("--repeats", type=int, default=None, help="repeats of each timing")
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    hours = args.hours or (1.0 if args.quick else 12.0)
    rate = 1 if args.quick else 10
    repeats = args.repeats or (1 if args.quick else 3)
    results: dict = {}
    rows = [("measurement", "value", "target", "meets")]
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        for key, otf in (("e2e", 0), ("e2e-otf", 3)):
            if key not in only and not (key == "e2e" and "writer" in only):
                continue
            e = bench_e2e(work / key, hours, rate, repeats if key in only else 1,
                          2 if otf and args.quick else otf,
                          (10.0, 15.0) if args.quick else (30.0, 60.0))
            plan = e.pop("plan")
            results[key] = e
            if key in only:
                rows += [
                    (f"{key}: plan of a {hours:g} h night, {e['tracks']} tracks, {e['maps']} "
                     f"OTF maps, {rate:g} Hz, {e['samples']} samples",
                     f"{e['plan_s']:.1f} s", "", ""),
                    (f"{key}: floor (mcap writer alone, {e['messages']} messages)",
                     f"{e['floor_s']:.1f} s ({e['us_per_message_floor']:.1f} us/msg)", "", ""),
                    (f"{key}: plan / floor", f"{e['ratio']:.2f} x", "<= 2.0 x",
                     "yes" if e["ratio"] <= 2.0 else "NO"),
                    (f"{key}: setpoints per second", f"{e['setpoints_per_s']:.0f}", "", "")]
            if key == "e2e" and "writer" in only:
                results["writer"] = bench_writer(work / key, plan, repeats,
                                                 20_000 if args.quick else WRITER_MESSAGES)
        if "astrometry" in only:
            a = results["astrometry"] = bench_astrometry(args.quick)
            rows += [("astrometry: atco13 / fast path", f"{a['ratio']:.1f} x", ">= 50 x",
                      "yes" if a["ratio"] >= 50 else "NO"),
                     ("astrometry: max separation", f"{a['sep_arcsec']:.4f} arcsec",
                      "<= 0.05 arcsec", "yes" if a["sep_arcsec"] <= 0.05 else "NO")]
        if "cold" in only:
            c = results["cold"] = bench_cold(work, repeats if args.quick else max(repeats, 7))
            rows += [("cold start: plan of a 1-minute track", f"{c['plan_s']:.2f} s", "", ""),
                     (f"cold start: bare python -c '{BARE}'", f"{c['bare_s']:.2f} s", "", ""),
                     ("cold start: plan / bare imports", f"{c['ratio']:.2f} x", "<= 2 x",
                      "yes" if c["ratio"] <= 2.0 else "NO"),
                     (f"cold start: the writer alone (import mcap.writer, write the "
                      f"{c['messages']} messages)", f"{c['writer_s']:.3f} s", "", ""),
                     ("cold start: (bare + writer alone) / bare imports",
                      f"{c['floor_ratio']:.2f} x", "", ""),
                     ("cold start: fastplan's own share (plan - bare - writer)",
                      f"{c['own_s']:.3f} s", "", ""),
                     ("cold start: plan / floor (bare + writer alone)",
                      f"{c['floor_plan_ratio']:.2f} x", "<= 1.5 x",
                      "yes" if c["floor_plan_ratio"] <= 1.5 else "NO")]
        if "memory" in only:
            m = results["memory"] = bench_memory(args.quick)
            rows += [(f"memory: peak RSS, {m['span_h']:g} h at {m['rate_hz']} Hz "
                      f"({m['wall_s']:.0f} s)", f"{m['peak_rss_mb']:.0f} MB", "< 500 MB",
                      "yes" if m["below_goal"] else "NO")]
        if "validate" in only:
            v = results["validate"] = bench_validate(work, repeats, args.quick)
            rows += [(f"validate: {n}", f"{t:.2f} s", "<= 1 s", "yes" if t <= 1.0 else "NO")
                     for n, t in v["examples"].items()]
            rows += [(f"validate: {n}", f"{t:.1f} s", "< 30 s", "yes" if t < 30 else "NO")
                     for n, t in v["long"].items()]
        if "read" in only:
            plan = args.read_plan or read_plan_for_bench(work, args.quick)
            r = results["read"] = bench_read(work, plan, repeats, args.read_baseline)
            rows += _read_rows(r)
    print(_table(rows))
    if "writer" in results:
        w = results["writer"]
        print(f"\nwriter settings ({w[0]['messages']} messages, the writer alone; read = "
              "decompress and split the records):")
        print(_table([("compression", "chunk", "write s", "read s", "MB")] + [
            (r["compression"], f"{r['chunk_kib']} KiB", f"{r['write_s']:.2f}",
             f"{r['read_s']:.2f}", f"{r['mb']:.1f}") for r in w]))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
