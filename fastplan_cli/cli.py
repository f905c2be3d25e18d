"""The command line: ``fastplan plan REQUEST -o OUT.mcap`` and friends. Click only: the use
cases are in :mod:`fastplan_cli.app`.

Exceptions become exit codes in :func:`fastplan_cli.app.error_lines` and are printed here:
0 success, 1 a valid request that cannot be planned, 2 an invalid request or usage. No
traceback unless ``--debug``.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import click

from . import __version__
from .app import EXIT_INFEASIBLE, EXIT_INVALID, EXIT_OK, error_lines
from .errors import Terminated
from .processes import idle_blas_threads_sleep, keep_freed_memory


def _fail(exc: BaseException, debug: bool, file: Path | None = None) -> int:
    if debug:
        import traceback
        traceback.print_exception(exc, file=sys.stderr)
    code, lines = error_lines(exc, file)
    for line in lines:
        click.echo(line, err=True)
    return code


def _guard(ctx, fn, *args, **kwargs):
    """Call ``fn``; on an exception print its lines and exit with its code."""
    try:
        return fn(*args, **kwargs)
    except BaseException as exc:  # noqa: BLE001 - the one place errors become exit codes
        if isinstance(exc, SystemExit) and not isinstance(exc, Terminated):
            raise
        ctx.exit(_fail(exc, ctx.obj["debug"]))


class _Progress:
    """A progress bar on stderr while a long command runs, only when stderr is a terminal and
    the output is for people (not -q, not --json): ``tick(done, total)``."""

    def __init__(self, label: str, show: bool):
        self.label = label
        self.show = show and sys.stderr.isatty()
        self.bar = None

    def __enter__(self):
        return self.tick

    def tick(self, done: int, total: int) -> None:
        if not self.show or total <= 0:
            return
        if self.bar is None:
            self.bar = click.progressbar(length=total, label=self.label, file=sys.stderr,
                                         show_percent=True)
            self.bar.__enter__()
        self.bar.update(done - self.bar.pos)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)
        return False


def _file_progress(label: str, show: bool, paths):
    """``(progress, callback)``: a :class:`_Progress` over the bytes of ``paths``, and the
    ``callback(done_bytes)`` the readers call."""
    import os
    total = 0
    for p in paths:
        try:
            total += os.stat(p).st_size
        except OSError:
            pass
    bar = _Progress(label, show)
    return bar, lambda done: bar.tick(done, total)


def _verbosity(f):
    f = click.option("-v", "--verbose", is_flag=True, help="Say more on stderr.")(f)
    return click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")(f)


def _finite(ctx, param, value):
    import math
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"{value!r} is not a finite number")
    return value


def _planning_options(f):
    f = click.option("--iers", "iers_file", type=click.Path(dir_okay=False, path_type=Path),
                     default=None, help="IERS finals2000A table for UT1-UTC and polar "
                     "motion.")(f)
    f = click.option("--rate-hz", type=float, default=None, help="Setpoint rate; overrides "
                     "the request's and the config's.")(f)
    return click.option("--config", default=None, help="Config name (fast) or file; "
                        "overrides the request's.")(f)


class _Group(click.Group):
    """The ``fastplan`` group: ``--debug`` is accepted anywhere before ``--``, and click's own
    usage errors are one ``error:`` line (exit 2) like every other error."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **kw):
        args = list(sys.argv[1:] if args is None else args)
        end = args.index("--") if "--" in args else len(args)
        if "--debug" in args[:end]:
            args = ["--debug"] + [a for a in args[:end] if a != "--debug"] + args[end:]
        previous = _on_sigterm()
        keep_freed_memory()
        idle_blas_threads_sleep()
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **kw)
        except (KeyboardInterrupt, Terminated) as exc:
            code = _fail(exc, "--debug" in args[:1])
        except click.exceptions.NoArgsIsHelpError as exc:
            click.echo(exc.ctx.get_help() if exc.ctx else str(exc), err=True)
            code = EXIT_INVALID
        except click.ClickException as exc:
            where = f"; see '{exc.ctx.command_path} --help'" if getattr(exc, "ctx", None) \
                else ""
            click.echo(f"error: {_one_line(exc.format_message())}{where}", err=True)
            code = exc.exit_code
        except click.Abort:
            click.echo("error: interrupted; no output written", err=True)
            code = 130
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else 0)


def _terminate(signum, frame):
    raise Terminated()


def _on_sigterm():
    """Handle SIGTERM like SIGINT: raise :class:`Terminated` where the program is (temporary
    files are removed, the chunk process ended; exit 143). Returns the previous handler (None
    outside the main thread, where signals cannot be handled)."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _terminate)


def _one_line(text: str) -> str:
    return " ".join(text.split())


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="fastplan")
@click.option("--debug", is_flag=True, help="Show tracebacks.")
@click.pass_context
def main(ctx, debug):
    """Plan the feed support system of FAST from an observation request.

    \b
    Example:
      fastplan plan crab-track.yaml -o crab.mcap
    """
    ctx.obj = {"debug": debug}


def _warn(request_path, warnings) -> None:
    for w in warnings:
        click.echo(f"warning: {request_path}: {w}", err=True)


@main.command("plan")
@click.argument("request", type=click.Path(dir_okay=False, allow_dash=True, path_type=Path))
@click.option("-o", "--output", "out", required=True, type=click.Path(
              dir_okay=False, allow_dash=True, path_type=Path),
              help="Output MCAP file (written atomically; - for standard output).")
@_planning_options
@click.option("--scene", is_flag=True, help="Also write /scene (foxglove.SceneUpdate: the six "
              "sagging cables) at 1 Hz, for Foxglove's 3D panel; see docs/viewing.md for "
              "what it costs.")
@_verbosity
@click.pass_context
def plan_cmd(ctx, request, out, config, rate_hz, iers_file, scene, quiet, verbose):
    """Plan REQUEST into an MCAP file of timed setpoints (REQUEST - reads standard input).

    \b
    Example:
      fastplan plan configs/requests/crab-track.yaml -o crab.mcap
      fastplan example crab-track | fastplan plan - -o - > crab.mcap
    """
    import time
    t0 = time.perf_counter()
    from .app import run_plan
    with _Progress("planning", not quiet) as planning, \
            _Progress("writing", not quiet) as tick:
        summary = _guard(ctx, run_plan, request, out, config, rate_hz, iers_file, scene,
                         progress=tick, planning=planning)
    if not quiet:
        _warn(request, summary["warnings"])
        where = "standard output" if str(out) == "-" else out
        click.echo(f"wrote {where} ({summary['samples']} samples per topic)", err=True)
        if verbose:
            from .units import utc
            click.echo(f"planned {utc(summary['start_ns'], digits=3)} to "
                       f"{utc(summary['end_ns'], digits=3)} in "
                       f"{time.perf_counter() - t0:.2f} s", err=True)


@main.command("validate")
@click.argument("requests", nargs=-1, required=True,
                type=click.Path(dir_okay=False, path_type=Path))
@_planning_options
@click.option("--full", is_flag=True, help="Check the limits at every sample, as plan does "
              "(as slow as planning); default: once a second.")
@click.option("--plans-dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Directory of the plans that start_from: {plan: P} names (DIR/P), e.g. a "
              "batch's --out-dir; default: beside the request.")
@click.option("--format", "fmt", type=click.Choice(["text", "json", "github"]), default="text",
              show_default=True, help="Problems as error lines on stderr (text), one JSON "
              "object per line on stdout (json: file, line, column, field, message, "
              "exit_code), or GitHub Actions annotations on stdout (github).")
@_verbosity
@click.pass_context
def validate_cmd(ctx, requests, config, rate_hz, iers_file, full, plans_dir, fmt, quiet,
                 verbose):
    """Check REQUEST files as plan would, without writing anything.

    Same messages and exit codes as plan (0 valid, 1 infeasible, 2 invalid; with several
    files the largest); each message names its file. The per-sample limit checks run once a
    second of plan time unless --full, so a violation shorter than that is reported only by
    plan or --full.

    \b
    Example:
      fastplan validate configs/requests/*.yaml
      fastplan validate tonight/night-2.yaml --plans-dir plans/
    """
    from .app import problems_of, run_validate
    worst = EXIT_OK
    for path in requests:
        try:
            with _Progress(f"planning {path}", not quiet and fmt == "text") as planning:
                summary = run_validate(path, config, rate_hz, iers_file, full, plans_dir,
                                       planning=planning)
        except Exception as exc:  # noqa: BLE001 - mapped to exit codes in one place
            if fmt == "text":
                worst = max(worst, _fail(exc, ctx.obj["debug"], path))
                continue
            code, _ = error_lines(exc, path)
            worst = max(worst, code)
            for p in problems_of(exc, path):
                click.echo(_machine_line(p, code, fmt))
            continue
        if not quiet:
            _warn(path, summary["warnings"])
            extra = f", limits checked at {summary['checked']}" if verbose else ""
            click.echo(f"ok: {path} ({summary['samples']} samples per topic{extra})", err=True)
    ctx.exit(worst)


def _machine_line(p: dict, code: int, fmt: str) -> str:
    """One problem as a JSON line or a GitHub Actions annotation."""
    if fmt == "json":
        import json
        return json.dumps({**p, "exit_code": code}, ensure_ascii=False)

    def prop(v):   # GitHub's escaping of annotation properties and messages
        return str(v).replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A") \
            .replace(":", "%3A").replace(",", "%2C")
    where = f"file={prop(p['file'])}"
    if p["line"]:
        where += f",line={p['line']},col={p['column']}"
    title = f"fastplan: {p['field']}" if p["field"] else "fastplan"
    message = str(p["message"]).replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    return f"::error {where},title={prop(title)}::{message}"


@main.command("batch")
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out-dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Directory of the plans (created if missing; locked while planning).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: the number of CPUs].")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary on stdout.")
@click.option("--force", is_flag=True, help="Replan even requests whose plan is up to date.")
@_planning_options
@_verbosity
@click.pass_context
def batch_cmd(ctx, inputs, out_dir, jobs, as_json, force, config, rate_hz, iers_file, quiet,
              verbose):
    """Plan every request in INPUT files and directories into --out-dir.

    A request file becomes OUT_DIR/<stem>.mcap; a request found in a directory (*.yaml,
    *.yml, recursively) keeps its relative path. Requests run in parallel; one failure does not
    stop the others. A plan whose metadata records the same request, config, version and rate
    is skipped as up to date unless --force. Exit 0 when all succeed, 1 when any failed, 2 for
    usage errors (including another batch holding OUT_DIR/.fastplan.lock).

    \b
    Example:
      fastplan batch tonight/ --out-dir plans/ --jobs 4 --json > plans/summary.json
    """
    import functools
    import os
    import time

    from . import batch
    from .app import batch_task

    t0 = time.perf_counter()
    found = _guard(ctx, batch.discover, inputs, out_dir)
    task = functools.partial(batch_task, force=force, config=config, rate_hz=rate_hz,
                             iers_file=iers_file)
    workers = jobs or os.cpu_count() or 1

    def run():
        # Imported before the workers fork, so that each inherits them instead of importing.
        from .plan import checks, planner  # noqa: F401
        from .output import mcap_io, reader
        from .input import request
        out_dir.mkdir(parents=True, exist_ok=True)
        with batch.DirLock(out_dir) as lock:
            # Chained requests (start_from: {plan}) run after the plan they start from.
            waves = batch.chain_waves(found)
            show_bar = not quiet and sys.stderr.isatty()
            results = []
            if not show_bar:
                for wave in waves:
                    results += batch.run(wave, task, workers, close_fds=(lock.fd,))
                return results
            with click.progressbar(length=len(found), label="planning", file=sys.stderr,
                                   show_pos=True) as bar:
                for wave in waves:
                    results += batch.run(wave, task, workers, on_done=lambda r: bar.update(1),
                                         close_fds=(lock.fd,))
            return results

    results = _guard(ctx, run)
    wall = time.perf_counter() - t0
    if as_json:
        from .report.info import dumps
        click.echo(dumps(batch.summary_json(results, out_dir, wall)))
    if not quiet:
        for line in batch.summary_text(results, wall, verbose):
            click.echo(line, err=True)
    ctx.exit(batch.exit_code(results))


@main.command("info")
@click.argument("plan", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON (SI units, "
              "rad, ns).")
@_verbosity
@click.pass_context
def info_cmd(ctx, plan, as_json, quiet, verbose):
    """Summarise a plan: observations, segments, efficiency, peaks against limits.

    \b
    Example:
      fastplan info crab.mcap
      fastplan info crab.mcap --json | jq .feed
    """
    from .report.info import dumps, format_summary, summarise

    bar, tick = _file_progress("reading", not (quiet or as_json), [plan])
    with bar:
        info = _guard(ctx, summarise, plan, progress=tick)
    if as_json:
        click.echo(dumps(info))
    elif not quiet:
        click.echo(format_summary(info))


@main.command("diff")
@click.argument("a", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("b", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--atol", type=click.FloatRange(min=0), default=1e-9, show_default=True,
              callback=_finite, help="Absolute tolerance, in each field's SI unit (m, rad, "
              "m/s, ...).")
@click.option("--rtol", type=click.FloatRange(min=0), default=1e-9, show_default=True,
              callback=_finite, help="Relative tolerance: |a-b| <= atol + rtol max(|a|, |b|).")
@click.option("--ignore-version", is_flag=True, help="Ignore the version fields of the "
              "metadata (version, numpy/pyerfa/mcap_version) and the header's library.")
@_verbosity
@click.pass_context
def diff_cmd(ctx, a, b, atol, rtol, ignore_version, quiet, verbose):
    """Compare two plans (golden-file test): exit 0 if equal within tolerance, else 1.

    Compares every topic's message count, times and values, the metadata and the
    attachments; the report names, per topic, the first differing messages and the largest
    difference per field.

    \b
    Example:
      fastplan diff golden/crab.mcap crab.mcap --atol 1e-9 --ignore-version
    """
    from .report.info import diff_files, format_diff

    bar, tick = _file_progress("comparing", not quiet, [a, b])
    with bar:
        report = _guard(ctx, diff_files, a, b, atol, rtol, ignore_version, progress=tick)
    if not report.equal:
        if not quiet:
            click.echo(format_diff(report, None if verbose else 6))
        ctx.exit(EXIT_INFEASIBLE)
    if verbose:
        click.echo(format_diff(report))


@main.command("plot")
@click.argument("plan", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False,
              path_type=Path), help="Image file: .png, .pdf, .svg, .jpg or any format "
              "matplotlib writes.")
@click.option("--what", type=click.Choice(["feed", "cables", "rotator", "beams", "sky",
                                           "all"]),
              default="all", show_default=True, help="Which figure.")
@_verbosity
@click.pass_context
def plot_cmd(ctx, plan, out, what, quiet, verbose):
    """Draw a plan against UTC: feed speed and acceleration, cable rates, A-B and multibeam
    angles, the feed's track; the beams or the beam centre of maps on the sky.

    Needs matplotlib: pip install 'fastplan[plot]'.

    \b
    Example:
      fastplan plot crab.mcap -o crab.png --what feed
    """
    from .report import plot

    from .output.mcap_io import check_target
    _guard(ctx, plot.pyplot)
    _guard(ctx, check_target, out, [plan])
    bar, tick = _file_progress("reading", not quiet, [plan])
    with bar:
        _guard(ctx, plot.plot_file, plan, out, what, progress=tick)
    if not quiet:
        click.echo(f"wrote {out}", err=True)


@main.command("schema")
@_verbosity
@click.pass_context
def schema_cmd(ctx, quiet, verbose):
    """Print the JSON Schema of the request format, for editors that validate YAML.

    \b
    Example:
      fastplan schema > fastplan-request.schema.json
      # then, first line of a request, for yaml-language-server:
      # yaml-language-server: $schema=fastplan-request.schema.json
    """
    import json
    from .app import request_schema
    click.echo(json.dumps(request_schema(), indent=2))


@main.command("layout")
@click.pass_context
def layout_cmd(ctx):
    """Print the Foxglove layout for plans: 3D views of the telescope following the cabin,
    plots of the feed and the cables against their limits, the segments and the log.

    \b
    Example:
      fastplan layout > fastplan-layout.json
      # Foxglove: Layouts > Import from file..., then open a plan made with fastplan plan
    """
    from .output.foxglove import layout_bytes
    click.echo(layout_bytes().decode(), nl=False)


@main.command("example")
@click.argument("name", required=False)
@_verbosity
@click.pass_context
def example_cmd(ctx, name, quiet, verbose):
    """Print a bundled example request (without NAME: list them).

    \b
    Example:
      fastplan example crab-track > crab.yaml && fastplan plan crab.yaml -o crab.mcap
    """
    from .app import examples as bundled
    examples = bundled()
    if name is None:
        for key in examples:
            click.echo(key)
        return
    if name not in examples:
        import difflib
        close = difflib.get_close_matches(name, list(examples), 1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        click.echo(f"error: no bundled example {name!r}{hint} (known: "
                   f"{', '.join(examples)})", err=True)
        ctx.exit(EXIT_INVALID)
    click.echo(examples[name].decode(), nl=False)
