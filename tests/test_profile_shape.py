"""``profile_shape: paper`` in the config (issue 14): the paper's triangular pulses (Eq. 17) in
the switches, parks, starts and terminations, the general solver (and one warning) where the
shape is not defined, the shape recorded in the plan, and the default unchanged."""

import fcntl
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from examples import GOLDEN_IERS, REQUESTS
from fastplan_cli.app import run_plan
from fastplan_cli.cli import main
from fastplan_cli.input.config import PROFILE_SHAPES, load_config
from fastplan_cli.motion import FALLBACK, SHAPES
from invariants import check_plan
from planio import read_plan

ROOT = Path(__file__).resolve().parents[1]
FAST = (ROOT / "configs" / "fast.yaml").read_text()
DEFAULT = "profile_shape: optimal\n"
SWITCHES = ("switch_line", "switch_focal")


def _plan(where: Path, name: str, shape: str, rigid: bool = False) -> Path:
    """The bundled example ``name`` at 1 Hz with the config's profile shape ``shape`` (and a
    rigid cabin: ``vibration: off``), planned once into ``where`` under a lock there (the
    pytest-xdist workers share it, as tests/examples.py's plans)."""
    tag = f"{name}-{shape}{'-rigid' if rigid else ''}"
    request, out = where / f"{tag}.yaml", where / f"{tag}.mcap"
    with open(where / f"{tag}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not out.exists():
            text = (REQUESTS / f"{name}.yaml").read_text()
            assert "config: fast\n" in text
            cfg = where / f"{shape}.yaml"
            cfg.write_text(FAST.replace(DEFAULT, f"profile_shape: {shape}\n"))
            text = text.replace("config: fast\n", f"config: {cfg}\n")
            if rigid:
                text = text.replace("version: 1\n", "version: 1\nvibration: off\n", 1)
            request.write_text(text)
            run_plan(request, out, None, 1, GOLDEN_IERS)
    return out


@pytest.fixture(scope="session")
def plans(tmp_path_factory, worker_id):
    if worker_id == "master":
        where = tmp_path_factory.mktemp("shapes")
    else:
        where = tmp_path_factory.getbasetemp().parent / "shapes"
        where.mkdir(exist_ok=True)
    done = {}

    def get(name, shape, rigid=False):
        key = (name, shape, rigid)
        if key not in done:
            done[key] = read_plan(_plan(where, name, shape, rigid))
        return done[key]
    return get


def _segments(data):
    return sorted((m for _, m in data.topics["/segments"]), key=lambda m: m["start_ns"])


def _durations(data, kinds):
    return [(s["end_ns"] - s["start_ns"]) / 1e9 for s in _segments(data) if s["kind"] in kinds]


def _longest_peak_run(data, seg) -> int:
    """The longest run of consecutive samples of ``seg`` whose feed acceleration is within 1 %
    of the segment's sampled peak: 1 or 2 at a triangle's apex (at 1 Hz, 1 % of 25 mm/s^2 is
    0.16 s of a 1.56 mm/s^3 ramp), the plateau's length for a trapezoid."""
    t = data.times("/feed")
    a = np.linalg.norm(data.vec("/feed", "acceleration"), axis=1)
    x = a[(t >= seg["start_ns"]) & (t < seg["end_ns"])]
    best = run = 0
    for near in x >= 0.99 * x.max():
        run = run + 1 if near else 0
        best = max(best, run)
    return best


def test_the_names_the_config_accepts_are_the_shapes():
    assert PROFILE_SHAPES == tuple(SHAPES)
    assert FAST.count(DEFAULT) == 1
    assert load_config("fast").profile_shape == "optimal"


@pytest.mark.parametrize("name", ["crab-track", "drift", "onoff"])
def test_paper_plans_are_sound_and_record_their_shape(plans, example_data, name):
    paper = plans(name, "paper")
    problems = check_plan(paper)
    assert not problems, "\n".join(problems[:20])
    meta = paper.metadata["fastplan"]
    assert meta["profile_shape"] == "paper"
    assert json.loads(paper.attachments["config.json"].data)["profile_shape"] == "paper"
    optimal = example_data(name)
    assert "profile_shape" not in optimal.metadata["fastplan"]
    assert "profile_shape" not in json.loads(optimal.attachments["config.json"].data)
    assert meta["config_sha256"] != optimal.metadata["fastplan"]["config_sha256"]
    # The paper's pulses are never faster: every switch leg (shaped against the cabin's
    # suspension, as the bundled config plans them) at least as long as the optimal one.
    a, b = _durations(optimal, SWITCHES), _durations(paper, SWITCHES)
    assert len(a) == len(b) > 0
    assert all(y >= x - 1e-6 for x, y in zip(a, b)), (a, b)


def test_switches_are_triangular_pulses(plans):
    paper, optimal = plans("drift", "paper", rigid=True), plans("drift", "optimal", rigid=True)
    assert not check_plan(paper)
    legs = [s for s in _segments(paper) if s["kind"] in SWITCHES]
    assert [s["kind"] for s in legs] == ["switch_line", "switch_focal", "switch_focal"]
    assert max(_longest_peak_run(paper, s) for s in legs) <= 2
    # The same switches in the optimal shape hold 25 mm/s^2 for V / A - A / J = 11 s.
    assert min(_longest_peak_run(optimal, s) for s in _segments(optimal)
               if s["kind"] in SWITCHES) >= 10
    # 2 V / A = 32 s per 400 mm/s change against V / A + A / J = 21 s: 11 s a leg at full
    # speed, 10.6 s for the 10 m line from park (no cruise: 4 sqrt(D / 2A) against 46 s).
    a, b = _durations(optimal, SWITCHES), _durations(paper, SWITCHES)
    assert a[0] == pytest.approx(46.0, abs=1e-6) and b[0] == pytest.approx(56.5685, abs=1e-4)
    assert [y - x for x, y in zip(a[1:], b[1:])] == pytest.approx([11.011, 11.011], abs=2e-3)


def test_the_general_solver_is_used_and_said_once_where_the_shape_is_not_defined(plans):
    paper = plans("onoff", "paper")
    warnings = paper.metadata["fastplan"]["warnings"].splitlines()
    assert warnings == [f"profile_shape paper: {FALLBACK} for the feed of 3 switch_focal "
                        "segments (they join states that move with the sky)"]
    info = json.loads(paper.metadata["fastplan"]["segments_info"])
    marked = [e for e in info if "general_solver" in e]
    # The three on/off changes (their ends move with the tracked positions), not the switch.
    assert [e["general_solver"] for e in marked] == ["feed"] * 3
    segs = _segments(paper)
    first_data = next(s["start_ns"] for s in segs if s["kind"] == "observe")
    assert all(e["kind"] == "switch_focal" for e in marked)
    changes = [s for s in segs if s["kind"] == "switch_focal" and s["start_ns"] > first_data]
    assert len(changes) == 3
    # ... whose boundary accelerations are indeed not zero (the feed on a tracked position).
    t = paper.times("/feed")
    a = np.linalg.norm(paper.vec("/feed", "acceleration"), axis=1)
    for s in changes:
        assert a[np.searchsorted(t, s["start_ns"]) - 1] > 1e-7       # m/s^2, on the track
    # Paper plans without such segments have no warning.
    assert "warnings" not in plans("crab-track", "paper").metadata["fastplan"]


def test_an_explicit_default_and_no_key_plan_the_same_bytes(tmp_path):
    text = (REQUESTS / "crab-track.yaml").read_text().replace("version: 1\n",
                                                              "version: 1\nvibration: off\n", 1)
    outs = []
    for tag, cfg in (("explicit", FAST), ("absent", FAST.replace(DEFAULT, ""))):
        where = tmp_path / tag          # the same request bytes beside either config
        where.mkdir()
        (where / "c.yaml").write_text(cfg)
        (where / "r.yaml").write_text(text.replace("config: fast\n", "config: c.yaml\n"))
        run_plan(where / "r.yaml", where / "p.mcap", None, 1, GOLDEN_IERS)
        outs.append((where / "p.mcap").read_bytes())
    assert outs[0] == outs[1]


@pytest.mark.parametrize("via", ["request", "flag"])
def test_a_bad_shape_is_one_line_naming_file_line_column_and_field(tmp_path, via):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(FAST.replace(DEFAULT, "profile_shape: triangular\n"))
    line = FAST[:FAST.index(DEFAULT)].count("\n") + 1
    text = (REQUESTS / "crab-track.yaml").read_text()
    req = tmp_path / "r.yaml"
    if via == "request":
        req.write_text(text.replace("config: fast\n", f"config: {cfg}\n"))
        args = ["validate", str(req)]
    else:
        req.write_text(text)
        args = ["validate", str(req), "--config", str(cfg)]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    assert r.stderr == (f"error: {cfg}:{line}:16: profile_shape: 'triangular' is not one of "
                        "optimal, paper\n")
