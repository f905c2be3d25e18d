"""The command line: ``fastplan plan REQUEST -o OUT.mcap`` and friends.

Exceptions are mapped to exit codes here and only here: 0 success, 1 a valid request that
cannot be planned, 2 an invalid request or usage. No traceback unless ``--debug``.
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path

import click

from . import __version__
from .errors import FastplanError, InfeasibleError, RequestError, UsageError

EXIT_OK, EXIT_INFEASIBLE, EXIT_INVALID = 0, 1, 2


def _fail(exc: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    if isinstance(exc, RequestError):
        for p in exc.problems:
            click.echo(p.format(), err=True)
        return EXIT_INVALID
    if isinstance(exc, UsageError):
        click.echo(f"error: {exc}", err=True)
        return EXIT_INVALID
    if isinstance(exc, InfeasibleError):
        click.echo(f"error: infeasible: {exc}", err=True)
        return EXIT_INFEASIBLE
    if isinstance(exc, FastplanError):
        click.echo(f"error: {exc}", err=True)
        return EXIT_INFEASIBLE
    if isinstance(exc, KeyboardInterrupt):
        click.echo("error: interrupted; no output written", err=True)
        return 130
    if isinstance(exc, OSError):
        click.echo(f"error: {exc.filename or ''}: {exc.strerror or exc}", err=True)
        return EXIT_INFEASIBLE
    click.echo(f"error: internal error: {type(exc).__name__}: {exc} (run with --debug for "
               "the traceback, and please report it)", err=True)
    return 3


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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


def run_plan(request_path: Path, out: Path, config: str | None, rate_hz: float | None,
             iers_file: Path | None) -> dict:
    """Parse, plan, check and write; returns a summary. Raises FastplanError subclasses."""
    from . import planner
    from .checks import violations
    from .mcap_io import Attachment, write_plan
    from .request import read_request

    request = read_request(request_path)
    options = planner.Options(config=config, rate_hz=rate_hz, iers=iers_file)
    plan, res = planner.build_plan(request, options)

    def check(sp):
        bad = violations(sp, res.config)
        if bad:
            v = bad[0]
            raise InfeasibleError(v.message(), observation=v.observation,
                                  mechanism=v.mechanism, quantity=v.quantity, value=v.value,
                                  limit=v.limit)

    attachments = [Attachment("request.yaml", "application/yaml", request.raw),
                   Attachment("config.json", "application/json", res.config.json_bytes())]
    write_plan(out, plan, planner.chunks(plan, res.config), plan.metadata, attachments, check)
    first, n = plan.grid()
    return {"samples": n, "start_ns": plan.start_ns, "end_ns": plan.end_ns}


@main.command("plan")
@click.argument("request", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "out", required=True, type=click.Path(dir_okay=False,
              path_type=Path), help="Output MCAP file (written atomically).")
@click.option("--config", default=None, help="Config name (fast) or file; overrides the "
              "request's.")
@click.option("--rate-hz", type=float, default=None, help="Setpoint rate; overrides the "
              "request's and the config's.")
@click.option("--iers", "iers_file", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="IERS finals2000A table for UT1-UTC and polar motion.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@click.pass_context
def plan_cmd(ctx, request, out, config, rate_hz, iers_file, quiet):
    """Plan REQUEST into an MCAP file of timed setpoints.

    \b
    Example:
      fastplan plan configs/requests/crab-track.yaml -o crab.mcap
    """
    try:
        summary = run_plan(request, out, config, rate_hz, iers_file)
    except BaseException as exc:  # noqa: BLE001 - the one place errors become exit codes
        if isinstance(exc, SystemExit):
            raise
        ctx.exit(_fail(exc, ctx.obj["debug"]))
    if not quiet:
        click.echo(f"wrote {out} ({summary['samples']} samples per topic)", err=True)


def _examples() -> dict[str, bytes]:
    import importlib.resources
    root = importlib.resources.files("fastplan_cli.configs").joinpath("requests")
    return {p.name.rsplit(".", 1)[0]: p.read_bytes() for p in sorted(root.iterdir(),
                                                                      key=lambda p: p.name)
            if p.name.endswith((".yaml", ".yml"))}


@main.command("example")
@click.argument("name", required=False)
@click.pass_context
def example_cmd(ctx, name):
    """Print a bundled example request (without NAME: list them).

    \b
    Example:
      fastplan example crab-track > crab.yaml && fastplan plan crab.yaml -o crab.mcap
    """
    examples = _examples()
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
