"""Long plans compute their chunks in a second process while the parent writes
(mcap_io._in_child: forked on Linux, spawned elsewhere). These tests force that path on short
plans (threshold 0) and check that it writes the same bytes (forked and spawned), carries
warnings, errors and their attributes back, leaves no output or temporary file behind on
failure, and never leaves the chunk process running. The tests that replace a function of the
planner in this process need the child to be forked (a spawned child imports its own)."""

from __future__ import annotations

import multiprocessing as mp
import pickle
import time
from pathlib import Path

import pytest

from fastplan_cli.plan import checks, planner
from fastplan_cli import app, cli
from fastplan_cli.output import mcap_io
from fastplan_cli.errors import InfeasibleError, MotionError, Problem, RequestError
from fastplan_cli.input.request import parse_request

from planio import read_plan

forked = pytest.mark.skipif(mcap_io.START_METHOD != "fork",
                            reason="replaces a function in this process, which a spawned "
                                   "child does not see")

REQUEST = b"""version: 1
config: fast
rate: 2 Hz
observations:
  - name: crab
    mode: track
    target: {ra: 83.633 deg, dec: 22.015 deg}
    start: 2026-12-13T17:00:00Z
    duration: 4 min
"""


@pytest.fixture
def request_file(tmp_path):
    p = tmp_path / "crab.yaml"
    p.write_bytes(REQUEST)
    return p


@pytest.fixture
def small_chunks(monkeypatch):
    # Several chunks even for a short plan, so the pipeline really runs ahead.
    monkeypatch.setattr(planner, "CHUNK_SAMPLES", 97)


def _plan(request_file, out, monkeypatch, pipeline: bool, start_method: str | None = None):
    monkeypatch.setattr(mcap_io, "PIPELINE_MIN_SAMPLES", 0)
    if start_method is not None:
        monkeypatch.setattr(mcap_io, "START_METHOD", start_method)
    return app.run_plan(request_file, out, None, None, None, pipeline=pipeline)


def _no_children():
    deadline = time.monotonic() + 10
    while mp.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    return not mp.active_children()


@pytest.mark.parametrize("start_method", [
    pytest.param("fork", marks=pytest.mark.skipif("fork" not in mp.get_all_start_methods(),
                                                  reason="no fork here")),
    "spawn"])
def test_same_bytes_in_one_process_and_two(request_file, tmp_path, monkeypatch, small_chunks,
                                           start_method):
    one, two = tmp_path / "one.mcap", tmp_path / "two.mcap"
    a = _plan(request_file, one, monkeypatch, pipeline=False)
    b = _plan(request_file, two, monkeypatch, pipeline=True, start_method=start_method)
    assert a == b and a["samples"] > 5 * planner.CHUNK_SAMPLES
    assert one.read_bytes() == two.read_bytes()
    assert _no_children()


def test_what_the_chunk_process_computes_pickles(request_file):
    """A spawned chunk process gets the plan, its chunks and its check pickled: the values
    after a round trip write the same items."""
    import functools

    from fastplan_cli.input.request import read_request
    plan, res = planner.build_plan(read_request(request_file), planner.Options())
    job = mcap_io.Prepared(plan, functools.partial(planner.chunks, plan, res.config, res.rule,
                                                   97),
                           app.OutputCheck(plan, res.config, []), res.config.geometry, False,
                           plan.metadata)
    back = pickle.loads(pickle.dumps(job))
    for x, y in zip(job, back, strict=True):
        assert (x[0] == y[0]).all() and x[1:] == y[1:]


class Strict(app.OutputCheck):
    """An output check that fails on the first chunk (module level: a spawned child imports
    it)."""

    def __call__(self, sp):
        raise InfeasibleError("cable 4 tension 1300 kN over the 1200 kN limit",
                              observation="crab", mechanism="cable 4", quantity="tension",
                              value=1.3e6, limit=1.2e6)


def test_a_limit_failing_in_a_spawned_chunk_process(request_file, tmp_path, monkeypatch,
                                                    small_chunks):
    """The check carried to a spawned child raises there, and the error arrives here with
    its fields; nothing is left behind."""
    monkeypatch.setattr(app, "OutputCheck", Strict)
    out = tmp_path / "fail.mcap"
    with pytest.raises(InfeasibleError) as info:
        _plan(request_file, out, monkeypatch, pipeline=True, start_method="spawn")
    assert info.value.mechanism == "cable 4" and info.value.value == 1.3e6
    assert isinstance(info.value.__cause__, mcap_io.RemoteTraceback)
    assert not out.exists() and list(tmp_path.iterdir()) == [request_file]
    assert _no_children()


@forked
def test_warnings_reach_the_metadata(request_file, tmp_path, monkeypatch, small_chunks):
    real = checks.enforce

    def enforce(sp, config, warnings, continuity=None):
        continuity = real(sp, config, warnings, continuity)
        if not warnings:
            warnings.append("cable tension: a warning made by the test")
        return continuity

    monkeypatch.setattr(checks, "enforce", enforce)
    out, said = {}, {}
    for pipeline in (False, True):
        path = tmp_path / f"w{pipeline}.mcap"
        said[pipeline] = _plan(request_file, path, monkeypatch, pipeline)["warnings"]
        out[pipeline] = read_plan(path).metadata["fastplan"]["warnings"]
    assert out[True] == out[False] == "cable tension: a warning made by the test"
    # and what the command prints: the chunk process's warnings, not this process's
    assert said[True] == said[False] == ["cable tension: a warning made by the test"]


@forked
def test_a_limit_failing_in_the_chunk_process(request_file, tmp_path, monkeypatch, small_chunks):
    calls = {"n": 0}

    def enforce(sp, config, warnings, continuity=None):
        calls["n"] += 1           # counted in the chunk process: the third chunk fails
        if calls["n"] == 3:
            raise InfeasibleError("cable 4 tension 1300 kN over the 1200 kN limit",
                                  observation="crab", mechanism="cable 4",
                                  quantity="tension", value=1.3e6, limit=1.2e6)

    monkeypatch.setattr(checks, "enforce", enforce)
    out = tmp_path / "fail.mcap"
    with pytest.raises(InfeasibleError) as info:
        _plan(request_file, out, monkeypatch, pipeline=True)
    exc = info.value
    assert str(exc) == "cable 4 tension 1300 kN over the 1200 kN limit"
    assert (exc.observation, exc.mechanism, exc.quantity, exc.value, exc.limit) == \
        ("crab", "cable 4", "tension", 1.3e6, 1.2e6)
    assert isinstance(exc.__cause__, mcap_io.RemoteTraceback)
    assert "in enforce" in str(exc.__cause__)     # where it was raised, in the child
    assert calls["n"] == 0        # never ran here
    assert not out.exists() and list(tmp_path.iterdir()) == [request_file]
    assert _no_children()


@forked
def test_exit_code_and_message_through_the_cli(request_file, tmp_path, monkeypatch,
                                               small_chunks, capsys):
    def enforce(sp, config, warnings, continuity=None):
        raise InfeasibleError("A-B rotator rate over its limit; lower the scan speed")

    monkeypatch.setattr(checks, "enforce", enforce)
    monkeypatch.setattr(mcap_io, "PIPELINE_MIN_SAMPLES", 0)
    out = tmp_path / "x.mcap"
    with pytest.raises(SystemExit) as info:
        cli.main(["plan", str(request_file), "-o", str(out), "-q"])
    assert info.value.code == 1
    err = capsys.readouterr().err
    assert "A-B rotator rate over its limit" in err and "Traceback" not in err
    assert not out.exists()
    assert _no_children()


@forked
def test_writer_failing_stops_the_chunk_process(request_file, tmp_path, monkeypatch,
                                                small_chunks):
    real = mcap_io.PlanWriter.write_rows
    calls = {"n": 0}

    def write_rows(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(28, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(mcap_io.PlanWriter, "write_rows", write_rows)
    out = tmp_path / "full.mcap"
    with pytest.raises(OSError):
        _plan(request_file, out, monkeypatch, pipeline=True)
    assert not out.exists()
    assert _no_children()


def test_items_larger_than_a_pickle_frame_arrive_whole():
    """Items go through the pipe frame by frame: large arrays (which the pickler hands over
    as buffers), many small messages, and several items in a row arrive as they were sent."""
    import numpy as np
    big = np.arange(300_000, dtype=np.int64)
    msgs = [bytes([k % 251]) * (700 + k % 300) for k in range(20_000)]
    sent = [(big, [("/feed", msgs)], [(1, "/log", b"x")], ["w"]), (big[:3], [], [], []), 7]
    got = list(mcap_io._in_child(iter(sent)))
    assert len(got) == 3 and np.array_equal(got[0][0], big) and got[0][1:] == sent[0][1:]
    assert np.array_equal(got[1][0], big[:3]) and got[2] == 7
    assert _no_children()


def test_an_error_that_does_not_pickle(tmp_path, monkeypatch):
    class Odd(Exception):
        def __init__(self, a, b):
            super().__init__(a)
            self.b = b

    def items():
        yield 1
        raise Odd("odd", lambda: 0)

    it = mcap_io._in_child(items())
    assert next(it) == 1
    with pytest.raises(RuntimeError, match="Odd: odd"):
        next(it)
    assert _no_children()


@pytest.mark.parametrize("exc", [
    InfeasibleError("too little time", observation="crab", quantity="time", value=3.0,
                    limit=5.0),
    MotionError("x: no profile", axis="x", quantity="displacement", value=1.0, limit=None),
    RequestError([Problem("a.yaml", 3, 5, "target.ra", "write an angle")]),
])
def test_errors_pickle_with_their_fields(exc):
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc) and str(back) == str(exc)
    assert back.__dict__ == exc.__dict__


def _pipeline_of(job, pipeline):
    from fastplan_cli import batch
    return batch.Result(str(job.input), str(job.output), batch.PLANNED, 0, error=str(pipeline))


def test_batch_workers_plan_in_one_process(tmp_path):
    """Pool workers plan each request in one process (they already use the cores); a batch
    planned in its own process may use the second."""
    from fastplan_cli import batch
    jobs = [batch.Job(tmp_path / f"{k}.yaml", tmp_path / f"{k}.mcap") for k in range(3)]
    assert [r.error for r in batch.run(jobs, _pipeline_of, workers=2)] == ["False"] * 3
    assert [r.error for r in batch.run(jobs, _pipeline_of, workers=1)] == ["True"] * 3


def test_short_plans_stay_in_one_process(request_file, tmp_path, monkeypatch):
    started = []
    monkeypatch.setattr(mcap_io, "_in_child", lambda items: started.append(1) or items)
    app.run_plan(request_file, tmp_path / "s.mcap", None, None, None)
    assert not started            # 481 samples, under PIPELINE_MIN_SAMPLES
    monkeypatch.setattr(mcap_io, "PIPELINE_MIN_SAMPLES", 0)
    app.run_plan(request_file, tmp_path / "s.mcap", None, None, None)
    assert started == [1]
