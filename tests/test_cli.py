"""Exit codes, error lines and the atomic output of ``fastplan plan``."""

import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from fastplan_cli import __version__
from fastplan_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "requests" / "crab-track.yaml"


def short_track(tmp_path, dec="+22d00m52.2s", start="2026-12-13T16:00:00Z", extra=""):
    path = tmp_path / "r.yaml"
    path.write_text(f"version: 1\nrate: 1 Hz\n{extra}observations:\n  - name: src\n"
                    f"    mode: track\n    target: {{ra: \"05h34m31.94s\", dec: \"{dec}\"}}\n"
                    f"    start: {start}\n    duration: 2 min\n")
    return path


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_version():
    r = invoke("--version")
    assert r.exit_code == 0 and __version__ in r.output


HEAVY = ("numpy", "erfa", "mcap", "yaml", "zstandard", "lz4", "orjson", "matplotlib")
# Each command line in turn in one fresh interpreter; after each, the heavy packages imported.
_IMPORTS = """
import json, sys
from fastplan_cli.cli import main
for args in json.loads(sys.argv[1]):
    code = main.main(args, prog_name="fastplan", standalone_mode=False)
    print(json.dumps([args, code, sorted({m.split(".")[0] for m in sys.modules}
                                         & set(json.loads(sys.argv[2])))]), file=sys.stderr)
"""


def test_version_and_help_import_nothing_heavy():
    """--version and every --help answer before numpy, erfa, mcap or yaml are imported: they
    are what a shell completion or a user's first try runs, and must be instant."""
    import json
    commands = [["--version"], ["--help"]] + [[name, "--help"] for name in sorted(main.commands)]
    r = subprocess.run([sys.executable, "-c", _IMPORTS, json.dumps(commands), json.dumps(HEAVY)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    results = [json.loads(line) for line in r.stderr.splitlines()]
    assert [args for args, _, _ in results] == commands
    for args, code, heavy in results:
        assert code == 0 and heavy == [], (args, code, heavy)


def test_success(tmp_path):
    out = tmp_path / "p.mcap"
    r = invoke("plan", short_track(tmp_path), "-o", out)
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 0
    assert r.stderr.startswith(f"wrote {out} (")
    r = invoke("plan", short_track(tmp_path), "-o", out, "-q")
    assert r.exit_code == 0 and r.output == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.mcap", "r.yaml"]


def test_invalid_request_exits_2_without_output(tmp_path):
    req = short_track(tmp_path, start="2026-12-13T16:00:00")
    out = tmp_path / "p.mcap"
    r = invoke("plan", req, "-o", out)
    assert r.exit_code == 2
    assert r.stderr == (f"error: {req}:7:12: observations[0].start: '2026-12-13T16:00:00' has "
                        "no time zone; append 'Z' for UTC, e.g. '2026-12-13T16:00:00Z'\n")
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["r.yaml"]


def test_missing_file_is_a_clean_error(tmp_path):
    r = invoke("plan", tmp_path / "nope.yaml", "-o", tmp_path / "p.mcap")
    assert r.exit_code == 2
    assert r.stderr == f"error: {tmp_path / 'nope.yaml'}: cannot read request: No such file " \
                       "or directory\n"


def test_never_visible_target_exits_1(tmp_path):
    out = tmp_path / "p.mcap"
    r = invoke("plan", short_track(tmp_path, dec="-40d00m00s"), "-o", out)
    assert r.exit_code == 1
    assert r.stderr.startswith("error: infeasible: observation 'src': the target is at zenith "
                               "angle ")
    assert "it never comes within the limit on 2026-12-13" in r.stderr
    assert not out.exists()


def test_target_outside_the_limit_says_when_it_is_inside(tmp_path):
    # The Crab transits over FAST near 17:10 UTC in mid-December; at 08:00 UTC it is far off.
    r = invoke("plan", short_track(tmp_path, start="2026-12-13T08:00:00Z"), "-o",
               tmp_path / "p.mcap")
    assert r.exit_code == 1, r.output
    assert "beyond the 40 deg limit; that day (2026-12-13) it is within the limit from " in \
        r.stderr
    assert r.stderr.rstrip().endswith("UTC")


def test_failure_keeps_previous_output(tmp_path):
    out = tmp_path / "p.mcap"
    out.write_bytes(b"previous plan")
    r = invoke("plan", short_track(tmp_path, dec="-40d00m00s"), "-o", out)
    assert r.exit_code == 1 and out.read_bytes() == b"previous plan"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.mcap", "r.yaml"]


def test_rate_override_and_bad_rate(tmp_path):
    out = tmp_path / "p.mcap"
    r = invoke("plan", short_track(tmp_path), "-o", out, "--rate-hz", "2")
    assert r.exit_code == 0 and r.stderr.startswith(f"wrote {out} (")
    r = invoke("plan", short_track(tmp_path), "-o", out, "--rate-hz", "3")
    assert r.exit_code == 2
    assert r.stderr == "error: --rate-hz: 3 Hz has a period of 333333333.333 ns, not a whole " \
                       "number of ns; use a rate whose period is, e.g. '10 Hz', '8 Hz' or " \
                       "'2 Hz'\n"


def test_traceback_only_with_debug(tmp_path):
    req = short_track(tmp_path, dec="-40d00m00s")
    plain = subprocess.run([sys.executable, "-m", "fastplan_cli", "plan", str(req), "-o",
                            str(tmp_path / "p.mcap")], capture_output=True, text=True)
    assert plain.returncode == 1 and "Traceback" not in plain.stderr
    debug = subprocess.run([sys.executable, "-m", "fastplan_cli", "--debug", "plan", str(req),
                            "-o", str(tmp_path / "p.mcap")], capture_output=True, text=True)
    assert debug.returncode == 1 and "Traceback" in debug.stderr


def test_example_command():
    r = invoke("example")
    assert r.exit_code == 0 and "crab-track" in r.output.split()
    r = invoke("example", "crab-track")
    assert r.output.encode() == EXAMPLE.read_bytes()
    r = invoke("example", "nope")
    assert r.exit_code == 2 and r.stderr.startswith("error: no bundled example 'nope'")
