"""Planning many requests at once (``fastplan batch``): finding the requests, mapping them to
outputs, the lock on the output directory, running them in worker processes, and the summary.

Part of the command-line edge (it lists directories and takes a lock); the planning itself is
the ``task`` the CLI passes in, a picklable callable ``task(job) -> Result`` that never raises
for a failed request. One failure never stops the others.
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Iterable

from .errors import UsageError

LOCK_NAME = ".fastplan.lock"
PATTERNS = ("*.yaml", "*.yml")

PLANNED, UP_TO_DATE, FAILED = "planned", "up-to-date", "failed"


@dataclass(frozen=True)
class Job:
    input: Path
    output: Path
    start_plan: Path | None = None   # the batch output it chains from (start_from: {plan})


@dataclass(frozen=True)
class Result:
    """The outcome of one job. ``exit_code`` is what ``fastplan plan`` would have returned;
    ``error`` its message (lines joined by newlines); ``start_ns``/``end_ns`` the planned span;
    ``wall_s`` the time spent on the job; ``warnings`` what the plan had to assume (e.g. no
    Earth orientation for its dates); ``problems`` a failure's problems as
    {file, line, column, field, message}."""

    input: str
    output: str
    status: str                     # planned | up-to-date | failed
    exit_code: int
    error: str | None = None
    start_ns: int | None = None
    end_ns: int | None = None
    wall_s: float = 0.0
    warnings: tuple[str, ...] = ()
    problems: list | None = None

    def to_json(self) -> dict:
        from .units import NS
        d = asdict(self)
        d["warnings"] = list(self.warnings)
        d["duration_s"] = ((self.end_ns - self.start_ns) / NS
                           if self.start_ns is not None and self.end_ns is not None else None)
        return d


def _requests_in(directory: Path) -> list[Path]:
    found = set()
    for pattern in PATTERNS:
        for p in directory.rglob(pattern):
            rel = p.relative_to(directory)
            if p.is_file() and not any(part.startswith(".") for part in rel.parts):
                found.add(p)
    return sorted(found)


def discover(inputs: Iterable[Path], out_dir: Path) -> list[Job]:
    """One job per request: a file INPUT plans to ``out_dir/<stem>.mcap``, a request found in a
    directory INPUT to the same relative path under ``out_dir``. Raises :class:`UsageError`
    for a missing input, for no requests at all, and for two inputs that would write the same
    output."""
    jobs: list[Job] = []
    for raw in inputs:
        p = Path(raw)
        if p.is_dir():
            for f in _requests_in(p):
                jobs.append(Job(f, out_dir / f.relative_to(p).with_suffix(".mcap")))
        elif p.is_file():
            jobs.append(Job(p, out_dir / (p.stem + ".mcap")))
        else:
            raise UsageError(f"{p}: no such request file or directory")
    unique: dict[Path, Job] = {}
    for job in jobs:
        key = Path(os.path.abspath(job.output))
        other = unique.get(key)
        if other is None:
            unique[key] = job
        elif Path(os.path.abspath(other.input)) != Path(os.path.abspath(job.input)):
            raise UsageError(f"{other.input} and {job.input} would both write {job.output}; "
                             "rename one or plan them into different --out-dir")
    if not unique:
        raise UsageError(f"no requests ({' or '.join(PATTERNS)}) found in "
                         f"{' '.join(str(i) for i in inputs)}")
    return list(unique.values())


def chain_waves(jobs: list[Job]) -> list[list[Job]]:
    """Order chained requests: a request whose ``start_from: {plan: X.mcap}`` names the plan of
    another request of the batch (X beside the request, as ``fastplan plan`` would write it, or
    that request's output under --out-dir) runs in a later wave than it and chains from its
    output. Requests that cannot be read stay in the first wave (they fail there with their own
    message). Raises :class:`UsageError` for a cycle."""
    from .errors import FastplanError
    from .input.request import read_request
    by_sibling: dict[Path, Job] = {}
    for job in jobs:
        by_sibling[Path(os.path.abspath(job.input.with_suffix(".mcap")))] = job
        by_sibling[Path(os.path.abspath(job.output))] = job
    parent: dict[int, Job] = {}
    for i, job in enumerate(jobs):
        try:
            sf = read_request(job.input).start_from
        except FastplanError:
            continue
        if sf.kind != "plan":
            continue
        target = Path(sf.plan)
        if not target.is_absolute():
            target = job.input.parent / target
        up = by_sibling.get(Path(os.path.abspath(target)))
        if up is not None and up is not job:
            parent[i] = up
    index = {id(j): i for i, j in enumerate(jobs)}
    depth: dict[int, int] = {}

    def level(i: int, seen: tuple = ()) -> int:
        if i in seen:
            raise UsageError(f"{jobs[i].input}: its start_from plans form a cycle")
        if i not in depth:
            depth[i] = 0 if i not in parent else level(index[id(parent[i])], seen + (i,)) + 1
        return depth[i]

    waves: list[list[Job]] = []
    for i, job in enumerate(jobs):
        d = level(i)
        while len(waves) <= d:
            waves.append([])
        up = parent.get(i)
        waves[d].append(Job(job.input, job.output, up.output) if up is not None else job)
    return waves


def up_to_date(recorded: dict | None, expected: dict) -> bool:
    """Whether an output's metadata (``recorded``; None if there is no readable output)
    records the same inputs as ``expected`` (request_sha256, config_sha256, version and
    whatever else the caller includes, e.g. rate_hz)."""
    return recorded is not None and all(recorded.get(k) == v for k, v in expected.items())


class DirLock:
    """An exclusive, non-blocking ``flock`` on ``DIR/.fastplan.lock`` for the duration of a
    batch, so that overlapping runs (cron) never plan into the same directory at once. The
    file records the batch's PID. A lock whose recorded batch is no longer alive (held by an
    orphan that inherited it) is taken over: a fresh lock file replaces it. The file is left
    in place otherwise: removing it would let a third run lock a different inode."""

    def __init__(self, directory: Path):
        self.path = Path(directory) / LOCK_NAME
        self.fd: int | None = None

    def __enter__(self):
        from .processes import alive
        fd = self._try(self.path)
        if fd is None:
            holder = _recorded_pid(self.path)
            if holder is None or alive(holder):
                pid = f" (pid {holder})" if holder is not None else ""
                raise UsageError(f"another batch{pid} holds {self.path}; try again when it "
                                 "has finished")
            fd = self._take_over()
        self.fd = fd
        return self

    @staticmethod
    def _try(path: Path) -> int | None:
        import fcntl
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return fd

    def _take_over(self) -> int:
        fresh = self.path.with_name(f"{LOCK_NAME}.{os.getpid()}")
        fd = self._try(fresh)
        if fd is None:
            raise UsageError(f"another batch holds {self.path}; try again when it has "
                             "finished")
        os.replace(fresh, self.path)
        if os.stat(self.path).st_ino != os.fstat(fd).st_ino:   # another run took it over
            os.close(fd)
            raise UsageError(f"another batch holds {self.path}; try again when it has "
                             "finished")
        return fd

    def __exit__(self, *exc):
        import fcntl
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None
        return False


def _recorded_pid(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _guarded(task: Callable[..., Result], job: Job, pipeline: bool) -> Result:
    """Run ``task(job, pipeline=pipeline)`` and turn anything it lets escape into a failed
    result (exit 3). ``pipeline``: whether the plan may use a second process (not in a pool
    worker: the workers already use the cores)."""
    t0 = time.perf_counter()
    try:
        return task(job, pipeline=pipeline)
    except Exception as exc:  # noqa: BLE001 - one failure never stops the batch
        message = f"internal error: {type(exc).__name__}: {exc}"
        return Result(str(job.input), str(job.output), FAILED, 3, f"error: {message}",
                      wall_s=time.perf_counter() - t0, problems=[_problem(job, message)])


def _problem(job: Job, message: str) -> dict:
    return {"file": str(job.input), "line": 0, "column": 0, "field": "", "message": message}


def _in_worker(task: Callable[..., Result], job: Job) -> Result:
    """:func:`_guarded` in a pool worker, each plan in one process (the workers already use
    the cores): SIGTERM (from the batch, or from the kernel when the batch died) ends the
    worker once the plan's temporary file is removed on the way out."""
    from .errors import Terminated
    try:
        return _guarded(task, job, pipeline=False)
    except Terminated:
        os._exit(143)


def _worker_setup(parent_pid: int, close_fds: tuple):
    """Pool worker set-up: end with the batch and do not hold its lock (a worker that outlived
    its batch would hold the directory locked)."""
    from .processes import die_with_parent
    die_with_parent(parent_pid)
    for fd in close_fds:
        try:
            os.close(fd)
        except OSError:
            pass


def run(jobs: list[Job], task: Callable[..., Result], workers: int = 1,
        on_done: Callable[[Result], None] | None = None, close_fds: tuple = ()) -> list[Result]:
    """Run every job (``task(job, pipeline=...)``), ``workers`` at a time in separate
    processes (in this process when 1), and return the results in the order of ``jobs``. ``on_done`` is called in this process
    as each job finishes (for progress). The workers close ``close_fds`` (the lock) and end
    with this process; when it is interrupted (SIGINT, SIGTERM) they are terminated, which
    removes their temporary files."""
    for d in sorted({j.output.parent for j in jobs}):
        d.mkdir(parents=True, exist_ok=True)
    results: dict[int, Result] = {}
    if workers <= 1 or len(jobs) == 1:
        for i, job in enumerate(jobs):
            results[i] = _guarded(task, job, pipeline=True)
            if on_done:
                on_done(results[i])
        return [results[i] for i in range(len(jobs))]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    # fork: the workers inherit the imported planner (numpy, erfa, the config) instead of
    # importing it again, which costs about as much as planning a short request.
    method = "fork" if "fork" in mp.get_all_start_methods() else None
    ctx = mp.get_context(method)
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                               initializer=_worker_setup, initargs=(os.getpid(), close_fds))
    try:
        futures = {pool.submit(_in_worker, task, job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                results[i] = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker died (e.g. out of memory)
                job = jobs[i]
                message = f"worker failed: {type(exc).__name__}: {exc}"
                results[i] = Result(str(job.input), str(job.output), FAILED, 3,
                                    f"error: {message}", problems=[_problem(job, message)])
            if on_done:
                on_done(results[i])
    except BaseException:
        _terminate_workers(pool)
        raise
    pool.shutdown()
    return [results[i] for i in range(len(jobs))]


def _terminate_workers(pool) -> None:
    """SIGTERM to each worker (each removes its temporary file on the way out), then wait."""
    import signal
    procs = list(getattr(pool, "_processes", {}).values())   # the executor's own table
    for p in procs:
        try:
            os.kill(p.pid, signal.SIGTERM)
        except (ProcessLookupError, TypeError):
            pass
    pool.shutdown(wait=True, cancel_futures=True)


def exit_code(results: list[Result]) -> int:
    """0 when every request was planned or up to date, 1 when any failed."""
    return 1 if any(r.status == FAILED for r in results) else 0


def summary_json(results: list[Result], out_dir: Path, wall_s: float) -> dict:
    counts = {s: sum(r.status == s for r in results) for s in (PLANNED, UP_TO_DATE, FAILED)}
    return {"out_dir": str(out_dir), "exit_code": exit_code(results), "counts": counts,
            "wall_s": wall_s, "results": [r.to_json() for r in results]}


def summary_text(results: list[Result], wall_s: float, verbose: bool = False) -> list[str]:
    """Lines for people: each failure with its message (each planned or skipped request too
    when ``verbose``), then one count line."""
    lines = []
    for r in results:
        if r.status == FAILED:
            lines.append(f"failed: {r.input}")
            lines += [f"  {m}" for m in (r.error or "").splitlines()]
        elif verbose:
            lines.append(f"{r.status}: {r.input} -> {r.output} ({r.wall_s:.2f} s)")
        lines += [f"warning: {r.input}: {w}" for w in r.warnings]
    n = {s: sum(r.status == s for r in results) for s in (PLANNED, UP_TO_DATE, FAILED)}
    lines.append(f"batch: {n[PLANNED]} planned, {n[UP_TO_DATE]} up to date, {n[FAILED]} "
                 f"failed, of {len(results)} in {wall_s:.1f} s")
    return lines
