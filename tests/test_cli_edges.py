"""The CLI's edges: --rate-hz refused outside the request's range, warnings on stderr when
Earth orientation falls back to 0, --debug anywhere, one-line usage errors, -q/-v on every
command."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from fastplan_cli.cli import main
from test_cli import short_track


def invoke(*args, **kw):
    return CliRunner().invoke(main, [str(a) for a in args], **kw)


@pytest.mark.parametrize("rate", ["0", "inf", "-inf", "nan", "1e-300", "0.0001", "1e9"])
def test_rate_hz_outside_the_range_is_refused(tmp_path, rate):
    r = invoke("validate", short_track(tmp_path), "--rate-hz", rate)
    assert r.exit_code == 2, r.output
    assert r.stderr.startswith("error: --rate-hz: ") and "outside 0.1 to 1000 Hz" in r.stderr
    assert len(r.stderr.splitlines()) == 1


def test_falling_back_to_zero_earth_orientation_warns_on_stderr(tmp_path, monkeypatch):
    from fastplan_cli.input import iers
    monkeypatch.setattr(iers, "bundled_astropy_rows", lambda: None)
    r = invoke("plan", short_track(tmp_path), "-o", tmp_path / "p.mcap")
    assert r.exit_code == 0, r.output
    first = r.stderr.splitlines()[0]
    assert first.startswith(f"warning: {tmp_path / 'r.yaml'}: observation 'src': none: "
                            "UT1-UTC and polar motion taken as 0")
    r = invoke("validate", short_track(tmp_path))
    assert r.stderr.splitlines()[0] == first
    assert invoke("plan", short_track(tmp_path), "-o", tmp_path / "p.mcap", "-q").stderr == ""


def test_debug_is_accepted_anywhere(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\n")
    for args in (["--debug", "validate", bad], ["validate", bad, "--debug"],
                 ["validate", "--debug", bad]):
        r = invoke(*args)
        assert r.exit_code == 2 and "no such option" not in r.stderr, r.stderr


def test_click_usage_errors_are_one_line(tmp_path):
    for args in (["plan"], ["plan", "x.yaml"], ["nosuchcommand"], ["info", "--bogus", "x"],
                 ["batch", tmp_path, "--out-dir", tmp_path / "o", "--jobs", "0"]):
        r = invoke(*args)
        assert r.exit_code == 2, (args, r.output)
        lines = r.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (args, r.stderr)
        assert "--help" in lines[0]


@pytest.mark.parametrize("command", [["schema"], ["example"], ["example", "crab-track"]])
def test_schema_and_example_take_q_and_v(command):
    plain = invoke(*command)
    assert plain.exit_code == 0
    for flag in ("-q", "-v"):
        r = invoke(*command, flag)
        assert r.exit_code == 0 and r.stdout == plain.stdout, (command, flag, r.output)


def test_messages_are_capped_and_values_shortened(tmp_path):
    # A garbage IERS table: one line per bad row, capped.
    garbage = tmp_path / "finals.all"
    garbage.write_text("".join(f"{i:>6} garbage row that is not finals2000A at all\n"
                               for i in range(3000)))
    r = invoke("validate", short_track(tmp_path), "--iers", garbage)
    assert r.exit_code == 2
    lines = r.stderr.splitlines()
    assert len(lines) <= 21, len(lines)
    assert lines[-1].startswith(f"error: {garbage}: and ") and "more problems" in lines[-1]
    # A 900 kB value is not echoed in full.
    req = tmp_path / "long.yaml"
    req.write_text(short_track(tmp_path).read_text().replace("duration: 2 min",
                                                             "duration: " + "9" * 900_000))
    r = invoke("validate", req)
    assert r.exit_code == 2 and len(r.stderr) < 2000, len(r.stderr)


@pytest.mark.parametrize("old,new,expect", [
    ("duration: 2 min", "duration: \uff12 min", "'\uff12 min' is not a number with a unit"),
    ("duration: 2 min", "duration: 2\u00a0min", "unknown unit '\\xa0min'"),
    ("duration: 2 min", "duration: !!timestamp 2 min", "YAML tag tag:yaml.org,2002:timestamp"),
    ("duration: 2 min", "duration: ! 2 min", "YAML tag ! is not allowed"),
])
def test_values_the_json_schema_refuses_are_refused(tmp_path, old, new, expect):
    req = short_track(tmp_path)
    req.write_text(req.read_text().replace(old, new), encoding="utf-8")
    r = invoke("validate", req)
    assert r.exit_code == 2 and expect in r.stderr, r.stderr
    assert len(r.stderr.splitlines()) == 1


def _config(tmp_path, old, new):
    from fastplan_cli.input.config import bundled_config_bytes
    text = bundled_config_bytes("fast").decode()
    assert old in text
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text.replace(old, new))
    return cfg


@pytest.mark.parametrize("old,new,expect", [
    ("latitude: 25.652939 deg", "latitude: 1000 deg", "above the maximum 90 deg"),
    ("switch:       {speed: 400 mm/s", "switch:       {speed: 1e-300 mm/s",
     "below the minimum 1 mm/s"),
    ("- [0.0, 300.0, -30.0]", "- [259.8076, 150.0, -30.0]", "towers 1 and 2 are 0 m apart"),
])
def test_configs_that_would_crash_the_planner_are_refused(tmp_path, old, new, expect):
    r = invoke("validate", short_track(tmp_path), "--config", _config(tmp_path, old, new))
    assert r.exit_code == 2 and expect in r.stderr, r.stderr


def test_a_scan_slower_than_any_scan_is_refused(tmp_path):
    req = tmp_path / "otf.yaml"
    req.write_text("version: 1\nrate: 1 Hz\nobservations:\n  - name: m\n    mode: otf\n"
                   "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
                   "    start: 2026-12-13T16:00:00Z\n"
                   "    scan: {direction: ra, speed: 1e-300 arcsec/s, length: 10 arcmin, "
                   "rows: 2, spacing: 1 arcmin, pattern: zigzag}\n")
    r = invoke("validate", req)
    assert r.exit_code == 2 and "below the minimum 0.01 arcsec/s" in r.stderr, r.stderr


def test_validate_formats_json_and_github(tmp_path):
    import json
    bad = tmp_path / "bad.yaml"
    bad.write_text(short_track(tmp_path).read_text().replace("duration: 2 min",
                                                             "duration: 2 fortnights"))
    good = short_track(tmp_path)
    r = invoke("validate", bad, good, "--format", "json")
    assert r.exit_code == 2
    objs = [json.loads(line) for line in r.stdout.splitlines()]
    assert objs == [{"file": str(bad), "line": 8, "column": 15,
                     "field": "observations[0].duration", "message": objs[0]["message"],
                     "exit_code": 2}]
    assert "fortnights" in objs[0]["message"] and not objs[0]["message"].startswith("error")
    r = invoke("validate", bad, "--format", "github")
    assert r.exit_code == 2
    line, = r.stdout.splitlines()
    assert line.startswith(f"::error file={bad},line=8,col=15,title=fastplan%3A "
                           "observations[0].duration::")
    # An infeasible request is one problem without a position.
    far = short_track(tmp_path, dec="-60d00m00s")
    r = invoke("validate", far, "--format", "json")
    obj, = [json.loads(x) for x in r.stdout.splitlines()]
    assert r.exit_code == 1 and obj["exit_code"] == 1 and obj["line"] == 0
    assert obj["file"] == str(far) and obj["message"].startswith("infeasible: ")


def test_batch_json_lists_each_failures_problems(tmp_path):
    import json
    d = tmp_path / "in"
    d.mkdir()
    bad = d / "bad.yaml"
    bad.write_text("version: 1\nrate: 1 Hz\nobservations: []\nbogus: 1\n")
    r = invoke("batch", bad, "--out-dir", tmp_path / "out", "--json", "-q")
    assert r.exit_code == 1
    res, = json.loads(r.stdout)["results"]
    assert res["status"] == "failed" and res["problems"]
    for p in res["problems"]:
        assert set(p) == {"file", "line", "column", "field", "message"}
        assert p["file"] == str(bad) and p["line"] >= 1 and p["column"] >= 1


def test_progress_on_a_terminal_only(tmp_path):
    import os
    import pty
    import subprocess
    import sys
    plan = tmp_path / "p.mcap"
    assert invoke("plan", short_track(tmp_path), "-o", plan, "-q").exit_code == 0

    def stderr_on_a_tty(*args):
        master, slave = pty.openpty()
        r = subprocess.run([sys.executable, "-m", "fastplan_cli", *map(str, args)],
                           stdout=subprocess.PIPE, stderr=slave, cwd=tmp_path)
        os.close(slave)
        out = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
        os.close(master)
        return r, out.decode(errors="replace")

    r, err = stderr_on_a_tty("info", plan)
    assert r.returncode == 0 and "reading" in err and "100%" in err
    r, err = stderr_on_a_tty("info", plan, "--json")
    assert r.returncode == 0 and "reading" not in err and r.stdout.startswith(b"{")
    r, err = stderr_on_a_tty("plan", short_track(tmp_path), "-o", tmp_path / "q.mcap")
    assert r.returncode == 0 and "planning" in err and "writing" in err
    r, err = stderr_on_a_tty("validate", short_track(tmp_path))
    assert r.returncode == 0 and "planning" in err and "100%" in err
    r, err = stderr_on_a_tty("plan", short_track(tmp_path), "-o", tmp_path / "q.mcap", "-q")
    assert r.returncode == 0 and err == ""
    # Not a terminal: no bar.
    r = invoke("info", plan)
    assert "reading" not in r.stderr


def test_plot_output_is_checked_and_atomic(tmp_path):
    pytest.importorskip("matplotlib")
    plan = tmp_path / "p.mcap"
    assert invoke("plan", short_track(tmp_path), "-o", plan, "-q").exit_code == 0
    r = invoke("plot", plan, "-o", "/dev/null")
    assert r.exit_code == 2 and "is a device" in r.stderr
    r = invoke("plot", plan, "-o", plan)
    assert r.exit_code == 2 and "-o names an input" in r.stderr
    r = invoke("plot", plan, "-o", tmp_path / "f.nosuchformat")
    assert r.exit_code == 2 and "cannot write .nosuchformat" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["p.mcap", "r.yaml"]


import os  # noqa: E402


def test_onoff_offset_missing_a_component_is_zero(tmp_path):
    from fastplan_cli.input.request import parse_request
    text = ("version: 1\nobservations:\n  - name: o\n    mode: onoff\n"
            "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\"}\n"
            "    start: 2026-12-13T16:00:00Z\n    on_time: 60 s\n    off_time: 60 s\n"
            "    cycles: 1\n    off: {ra_offset: 30 arcmin}\n")
    obs = parse_request(text.encode(), "r.yaml").observations[0]
    import math
    assert obs.off.dec_offset == 0.0
    assert obs.off.ra_offset == pytest.approx(math.radians(0.5))
    both = parse_request(text.replace("{ra_offset: 30 arcmin}",
                                      "{ra_offset: 30 arcmin, dec_offset: 0 arcmin}").encode(),
                         "r.yaml").observations[0]
    assert both.off == obs.off


@pytest.mark.parametrize("xyz", ["x: 0 m, y: 0 m, z: -100 km", "x: 1000 km, y: 0 m, z: -160 m",
                                 "x: 0 m, y: 0 m, z: -20 m"])
def test_far_start_positions_are_outside_the_workspace(tmp_path, xyz):
    req = short_track(tmp_path, extra=f"start_from: {{{xyz}}}\n")
    r = invoke("validate", req)
    assert r.exit_code == 2, r.output
    assert "outside the cable robot's workspace (within 300 m of the sphere centre" in r.stderr
    assert len(r.stderr.splitlines()) == 1


def test_a_start_position_beyond_the_zenith_limit_is_refused_with_it(tmp_path):
    """A start position that points beyond the 40 deg cap (here 41.6 deg, found by the fuzz of
    shaped schedules: the output check refused its switch line instead, naming no remedy)
    is exit 2, one line with the angle, the limit and what to give; one within it plans."""
    req = short_track(tmp_path, extra="start_from: {x: -100.945 m, y: -11.850 m, "
                                      "z: -114.517 m}\n")
    r = invoke("validate", req)
    assert r.exit_code == 2, r.output
    assert len(r.stderr.splitlines()) == 1
    assert "points at zenith angle 41.590 deg" in r.stderr and "limit of 40 deg" in r.stderr
    assert "give a position within it" in r.stderr
    ok = short_track(tmp_path, extra="start_from: {x: -60.0 m, y: -10.0 m, z: -148.0 m}\n")
    assert invoke("validate", ok).exit_code == 0
