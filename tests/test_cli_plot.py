"""``fastplan plot``: a PNG per view, and a one-line hint when matplotlib is missing."""

import sys

import pytest
from click.testing import CliRunner

from fastplan_cli.cli import main
from test_cli import short_track

PNG = b"\x89PNG\r\n\x1a\n"


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    d = tmp_path_factory.mktemp("plot")
    out = d / "p.mcap"
    assert invoke("plan", short_track(d), "-o", out, "-q").exit_code == 0
    return out


@pytest.mark.parametrize("what", ["all", "cables"])
def test_plot_writes_a_png(plan, tmp_path, what):
    pytest.importorskip("matplotlib")
    fig = tmp_path / f"{what}.png"
    r = invoke("plot", plan, "-o", fig, "--what", what)
    assert r.exit_code == 0, r.output
    assert r.stderr == f"wrote {fig}\n"
    assert fig.read_bytes()[:8] == PNG and fig.stat().st_size > 20_000


def test_without_matplotlib_says_how_to_install_it(plan, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    r = invoke("plot", plan, "-o", tmp_path / "f.png")
    assert r.exit_code == 2
    assert r.stderr == "error: plotting needs matplotlib; install it with: pip install " \
                       "'fastplan[plot]'\n"
    assert not (tmp_path / "f.png").exists()


def test_bad_view_and_missing_plan(tmp_path):
    r = invoke("plot", tmp_path / "nope.mcap", "-o", tmp_path / "f.png", "--what", "sky")
    assert r.exit_code == 2 and "Invalid value for '--what'" in r.stderr
    pytest.importorskip("matplotlib")
    r = invoke("plot", tmp_path / "nope.mcap", "-o", tmp_path / "f.png")
    assert r.exit_code == 2
    assert r.stderr == f"error: {tmp_path / 'nope.mcap'}: cannot read plan: No such file or " \
                       "directory\n"
