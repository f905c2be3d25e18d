"""``fastplan validate``: the same messages and exit codes as ``plan``, nothing written."""

from click.testing import CliRunner

from fastplan_cli.cli import main
from test_cli import short_track


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_valid_request(tmp_path):
    req = short_track(tmp_path)
    r = invoke("validate", req)
    assert r.exit_code == 0, r.output
    assert r.stdout == ""
    assert r.stderr.startswith(f"ok: {req} (") and r.stderr.endswith(" samples per topic)\n")
    r = invoke("validate", req, "-q", "--full")
    assert r.exit_code == 0 and r.output == ""
    r = invoke("validate", req, "-v")
    assert ", limits checked at " in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.yaml"]


def test_same_messages_and_codes_as_plan(tmp_path):
    for kwargs, code in (({"start": "2026-12-13T16:00:00"}, 2), ({"dec": "-40d00m00s"}, 1)):
        req = short_track(tmp_path, **kwargs)
        v = invoke("validate", req)
        p = invoke("plan", req, "-o", tmp_path / "p.mcap")
        assert v.exit_code == p.exit_code == code
        # validate names the file of an infeasible request (it may check several).
        assert v.stderr == p.stderr.replace("error: infeasible:", f"error: {req}: infeasible:")
    assert v.stderr.startswith(f"error: {req}: infeasible: observation 'src': the target is at "
                               "zenith angle ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.yaml"]


def test_several_files_exit_with_the_worst(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    good = short_track(tmp_path / "a")
    bad = short_track(tmp_path / "b", start="2026-12-13T16:00:00")
    r = invoke("validate", bad, good, tmp_path / "nope.yaml")
    assert r.exit_code == 2
    lines = r.stderr.splitlines()
    assert lines[0] == (f"error: {bad}:7:12: observations[0].start: '2026-12-13T16:00:00' has "
                        "no time zone; append 'Z' for UTC, e.g. '2026-12-13T16:00:00Z'")
    assert lines[1].startswith(f"ok: {good} (")
    assert lines[2] == f"error: {tmp_path / 'nope.yaml'}: cannot read request: No such file " \
                       "or directory"
    r = invoke("validate")
    assert r.exit_code == 2 and "Missing argument 'REQUESTS...'" in r.stderr


def test_an_infeasible_file_among_several_is_named(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    good = short_track(tmp_path / "a")
    far = short_track(tmp_path / "b", dec="-40d00m00s")
    r = invoke("validate", good, far)
    assert r.exit_code == 1
    lines = r.stderr.splitlines()
    assert lines[0].startswith(f"ok: {good} (")
    assert lines[1].startswith(f"error: {far}: infeasible: observation 'src': ")
    assert len(lines) == 2


def test_plans_dir_finds_the_plan_a_request_starts_from(tmp_path):
    """A chained request planned by a batch starts from the batch's output, not from a plan
    beside it: --plans-dir says where."""
    src, out = tmp_path / "tonight", tmp_path / "plans"
    src.mkdir()
    first = short_track(src)
    second = src / "second.yaml"
    second.write_text(first.read_text().replace("version: 1\n", "version: 1\nstart_from: "
                                                "{plan: r.mcap}\n").replace("T16:00", "T16:10"))
    r = invoke("batch", src, "--out-dir", out, "-q")
    assert r.exit_code == 0, r.output
    assert (out / "r.mcap").exists() and not (src / "r.mcap").exists()
    r = invoke("validate", second)
    assert r.exit_code == 2 and "cannot use the earlier plan" in r.stderr
    r = invoke("validate", second, "--plans-dir", out)
    assert r.exit_code == 0, r.output
    assert r.stderr.startswith(f"ok: {second} (")
    r = invoke("validate", second, "--plans-dir", tmp_path / "nowhere")
    assert r.exit_code == 2
    assert f"cannot use the earlier plan: {tmp_path / 'nowhere' / 'r.mcap'}: cannot read plan" in r.stderr


def test_validate_checks_the_pose_plan_writes(tmp_path, monkeypatch):
    """``validate --full`` checks exactly the setpoints ``plan`` writes, with the default
    ``rule: optimal`` (a rule-less setpoint call once meant the fraction rule there: a cabin
    tilt 1.9 deg and a smallest tension 15 kN off)."""
    import numpy as np

    from fastplan_cli import app
    from fastplan_cli.input.config import load_config
    from planio import read_plan

    assert load_config("fast").pose_rule == "optimal"
    req = short_track(tmp_path)
    seen = []
    real = app.OutputCheck

    def spying(plan, config, warnings):
        check = real(plan, config, warnings)

        def both(sp):
            seen.append(sp)
            return check(sp)
        return both

    monkeypatch.setattr(app, "OutputCheck", spying)
    app.run_validate(req, None, None, None, full=True)
    checked = seen[:]
    seen.clear()
    app.run_plan(req, tmp_path / "p.mcap", None, None, None)
    written = read_plan(tmp_path / "p.mcap")
    for field in ("t_ns", "tensions", "cabin_tilt", "cabin_rotation", "ab", "cable"):
        a = np.concatenate([getattr(sp, field) for sp in checked], axis=-2 if field in
                           ("ab", "cable") else 0)
        b = np.concatenate([getattr(sp, field) for sp in seen], axis=-2 if field in
                           ("ab", "cable") else 0)
        np.testing.assert_array_equal(a, b, err_msg=field)
    tensions = written.arr("/cable_robot", "cable_tensions")
    np.testing.assert_array_equal(tensions, np.concatenate([sp.tensions for sp in checked]))
