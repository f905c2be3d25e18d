"""The use cases, without click: plan, validate, one request of a batch, and the exit code of
an exception. ``cli.py`` parses arguments and prints; everything it runs is here
(dependencies: cli -> app -> input, plan, output, report).
"""

from __future__ import annotations

import functools
from pathlib import Path

from .errors import FastplanError, InfeasibleError, RequestError, Terminated, UsageError

EXIT_OK, EXIT_INFEASIBLE, EXIT_INVALID = 0, 1, 2
VALIDATE_CHECK_PERIOD_NS = 1_000_000_000


def error_lines(exc: BaseException, file: Path | None = None) -> tuple[int, list[str]]:
    """The exit code and the one-line messages for an exception: the one place errors become
    exit codes (``plan``, ``validate`` and each request of ``batch`` use it). ``file``: the
    request the error is about, named by messages that do not name one themselves."""
    from .files import display
    if isinstance(exc, RequestError):
        return EXIT_INVALID, exc.lines()
    where = f"{display(file)}: " if file is not None else ""
    if isinstance(exc, UsageError):
        return EXIT_INVALID, [f"error: {where}{exc}"]
    if isinstance(exc, InfeasibleError):
        return EXIT_INFEASIBLE, [f"error: {where}infeasible: {exc}"]
    if isinstance(exc, FastplanError):
        return EXIT_INFEASIBLE, [f"error: {where}{exc}"]
    if isinstance(exc, KeyboardInterrupt):
        return 130, ["error: interrupted; no output written"]
    if isinstance(exc, Terminated):
        return 143, ["error: terminated; no output written"]
    if isinstance(exc, OSError):
        name = f"{display(exc.filename)}: " if exc.filename else ""
        return EXIT_INFEASIBLE, [f"error: {name}{exc.strerror or exc}"]
    return 3, [f"error: internal error: {type(exc).__name__}: {exc} (run with --debug for "
               "the traceback, and please report it)"]


def problems_of(exc: BaseException, file) -> list[dict]:
    """The problems of an exception as {file, line, column, field, message} (1-based line and
    column, 0 when unknown), for machine-readable output; an error that is not about a place in
    a file is one problem of ``file`` without a position."""
    if isinstance(exc, RequestError):
        return [{"file": p.file, "line": p.line, "column": p.column, "field": p.field,
                 "message": p.message} for p in exc.problems]
    _, lines = error_lines(exc)
    return [{"file": str(file), "line": 0, "column": 0, "field": "",
             "message": line.removeprefix("error: ")} for line in lines]


def check_limits(sp, config, warnings=None):
    """Raise InfeasibleError for the earliest limit exceeded in the setpoints ``sp``; collect
    warn-only ones (config ``tension_check: warn``) in ``warnings``."""
    from .plan.checks import enforce
    enforce(sp, config, warnings if warnings is not None else [])


class OutputCheck:
    """The check of each chunk of setpoints, in time order: the earliest limit exceeded
    raises InfeasibleError, warn-only ones (config ``tension_check: warn``) are collected in
    ``warnings``; continuity is checked between consecutive samples, across chunks too (the
    last sample of each chunk is kept for the next). A call returns the plan's own warnings
    and those, for the metadata. A value that pickles, so that the chunk process may be
    spawned rather than forked (``mcap_io.write_plan``)."""

    def __init__(self, plan, config, warnings: list):
        from .plan.checks import Continuity
        self.plan_warnings = tuple(plan.warnings)
        self.config = config
        self.warnings = warnings
        self.continuity = Continuity(tuple(s.limits for s in plan.segments))

    def __call__(self, sp) -> list:
        from .plan import checks
        self.continuity = checks.enforce(sp, self.config, self.warnings, self.continuity)
        return [*self.plan_warnings, *self.warnings]


def run_plan(request_path: Path, out: Path, config: str | None, rate_hz: float | None,
             iers_file: Path | None, scene: bool = False, start_plan: Path | None = None,
             progress=None, pipeline: bool = True, planning=None) -> dict:
    """Parse, plan, check and write; returns a summary. Raises FastplanError subclasses.
    ``planning(observations planned, observations)`` is called as the plan is made,
    ``progress(samples written, samples)`` as it is written; ``pipeline``:
    long plans may compute in a second process while writing (``mcap_io.write_plan``)."""
    from .input.request import read_request
    from .output.foxglove import Drawing
    from .output.mcap_io import Attachment, check_target, write_plan
    from .plan import planner

    check_target(out, [request_path, iers_file, start_plan])
    request = read_request(request_path)
    options = planner.Options(config=config, rate_hz=rate_hz, iers=iers_file)
    plan, res = planner.build_plan(request, options, start_plan, progress=planning)
    rule = res.rule
    extra = {"pose_rule": rule.to_dict()} if hasattr(rule, "to_dict") else None
    attachments = [Attachment("request.yaml", "application/yaml", request.raw),
                   Attachment("config.json", "application/json", res.config.json_bytes(extra))]
    # The chunks as a picklable call, their size fixed here: a spawned chunk process
    # computes them from these values alone.
    chunks = functools.partial(planner.chunks, plan, res.config, rule, planner.CHUNK_SAMPLES)
    warnings = write_plan(out, plan, chunks, plan.metadata, attachments,
                          OutputCheck(plan, res.config, []), geometry=res.config.geometry,
                          scene=scene, drawing=Drawing.of(res.config),
                          beams=planner.beam_sky(plan, res), progress=progress,
                          pipeline=pipeline)
    first, n = plan.grid()
    return {"samples": n, "start_ns": plan.start_ns, "end_ns": plan.end_ns,
            "warnings": warnings}


def run_validate(request_path: Path, config: str | None, rate_hz: float | None,
                 iers_file: Path | None, full: bool = False, plans_dir: Path | None = None,
                 planning=None) -> dict:
    """Everything ``plan`` checks, without writing: parse, ``planner.build_plan`` (which checks
    feasibility, e.g. the zenith-angle limit) and the sampled limit checks, on every sample when
    ``full``, else on a coarse grid (every whole second, or every sample if the rate is slower;
    the plan's first and last samples always). ``plans_dir``: where the plan named by
    ``start_from: {plan: P}`` is (as ``plans_dir/P``; a batch's --out-dir), instead of beside
    the request. Raises FastplanError subclasses."""
    import numpy as np

    from ._arrays import unique
    from .plan import planner
    from .input.request import read_request

    request = read_request(request_path)
    options = planner.Options(config=config, rate_hz=rate_hz, iers=iers_file)
    sf = request.start_from
    start_plan = Path(plans_dir) / sf.plan if plans_dir is not None and sf.kind == "plan" \
        and not Path(sf.plan).is_absolute() else None
    plan, res = planner.build_plan(request, options, start_plan, progress=planning)
    first, n = plan.grid()
    check = OutputCheck(plan, res.config, [])
    if full:
        for sp in planner.chunks(plan, res.config, res.rule):
            check(sp)
        checked = n
    else:
        step = max(1, VALIDATE_CHECK_PERIOD_NS // plan.period_ns)
        k = unique(np.append(np.arange(0, n, step, dtype=np.int64), n - 1)) if n else \
            np.zeros(0, dtype=np.int64)
        for k0 in range(0, k.size, planner.CHUNK_SAMPLES):
            part = k[k0:k0 + planner.CHUNK_SAMPLES]
            check(planner.setpoints(plan, res.config, first + part * plan.period_ns,
                                    res.rule))
        checked = int(k.size)
    return {"samples": n, "checked": checked, "start_ns": plan.start_ns, "end_ns": plan.end_ns,
            "warnings": list(plan.warnings)}


def batch_task(job, force: bool, config: str | None, rate_hz: float | None,
               iers_file: Path | None, pipeline: bool = True):
    """Plan one request of a batch (in a worker process, ``pipeline`` false, or in the batch's
    own); never raises for a failed request."""
    import time

    from . import __version__, batch
    from .output.reader import read_metadata

    t0 = time.perf_counter()
    try:
        if not force:
            recorded = read_metadata(job.output)
            if recorded is not None:
                from .plan import planner
                from .input.request import read_request
                request = read_request(job.input)
                res = planner.resolve(request, planner.Options(config, rate_hz, iers_file))
                expected = {"request_sha256": request.sha256,
                            "config_sha256": res.config.sha256(), "version": __version__,
                            "rate_hz": repr(res.rate_hz)}
                if job.start_plan is not None:
                    # A chained plan is up to date only if the plan it starts from still ends
                    # where it did.
                    import json as _json
                    p, angle, t_end = planner.load_end_state(job.start_plan,
                                                             request.start_from.where)
                    expected["start_state"] = _json.dumps(
                        {"position": p.tolist(), "multibeam": angle, "t_ns": t_end},
                        separators=(",", ":"))
                if batch.up_to_date(recorded, expected):
                    return batch.Result(str(job.input), str(job.output), batch.UP_TO_DATE,
                                        EXIT_OK, wall_s=time.perf_counter() - t0)
        summary = run_plan(job.input, job.output, config, rate_hz, iers_file,
                           start_plan=job.start_plan, pipeline=pipeline)
    except Exception as exc:  # noqa: BLE001 - mapped to exit codes in one place
        code, lines = error_lines(exc)
        return batch.Result(str(job.input), str(job.output), batch.FAILED, code,
                            "\n".join(lines), wall_s=time.perf_counter() - t0,
                            problems=problems_of(exc, job.input))
    return batch.Result(str(job.input), str(job.output), batch.PLANNED, EXIT_OK, None,
                        summary["start_ns"], summary["end_ns"], time.perf_counter() - t0,
                        tuple(summary["warnings"]))


def request_schema() -> dict:
    """The JSON Schema of the request format (for editors)."""
    from .input.request import REQUEST_SPEC
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "fastplan observation request, version 1",
            **REQUEST_SPEC.json_schema()}


def examples() -> dict[str, bytes]:
    from .input.config import bundled_root
    root = bundled_root().joinpath("requests")
    return {p.name.rsplit(".", 1)[0]: p.read_bytes() for p in sorted(root.iterdir(),
                                                                      key=lambda p: p.name)
            if p.name.endswith((".yaml", ".yml"))}
