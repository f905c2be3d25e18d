"""``fastplan plot``: a PNG per view, UTC time axes, the multibeam, the sky view, any format
matplotlib writes, and a one-line hint when matplotlib is missing."""

import sys

import numpy as np
import pytest
from click.testing import CliRunner

from fastplan_cli.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def plan(short_plan):
    return short_plan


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
    r = invoke("plot", tmp_path / "nope.mcap", "-o", tmp_path / "f.png", "--what", "moon")
    assert r.exit_code == 2 and "Invalid value for '--what'" in r.stderr
    pytest.importorskip("matplotlib")
    r = invoke("plot", tmp_path / "nope.mcap", "-o", tmp_path / "f.png")
    assert r.exit_code == 2
    assert r.stderr == f"error: {tmp_path / 'nope.mcap'}: cannot read plan: No such file or " \
                       "directory\n"


def _figure(monkeypatch, plan_path, what):
    """The figure ``plot --what`` draws, kept instead of saved."""
    from fastplan_cli.report import plot
    figs = []
    monkeypatch.setattr(plot, "_save", lambda fig, path: figs.append(fig))
    plot.plot_file(plan_path, "unused.png", what)
    return figs[0]


def test_time_axes_are_utc_and_observations_named(plan, monkeypatch):
    pytest.importorskip("matplotlib")
    from fastplan_cli.output.reader import read_plan
    fig = _figure(monkeypatch, plan, "all")
    axes = fig.axes
    bottom = [ax for ax in axes if ax.get_xlabel() == "time (UTC)"]
    assert len(bottom) == 2                   # the left column's and the zenith angle's
    fig.canvas.draw()
    ticks = [t.get_text() for t in bottom[0].get_xticklabels() if t.get_text()]
    assert ticks and all(":" in t for t in ticks), ticks      # HH:MM
    # The speed curve's x are the samples' UTC times as matplotlib date numbers.
    import matplotlib.dates as mdates
    t = read_plan(plan).topics["/feed"].t_ns
    x = axes[0].lines[0].get_xdata()
    assert mdates.num2date(x[0]).replace(tzinfo=None) == \
        np.datetime64(int(t[0]), "ns").astype("datetime64[us]").item()
    assert [a.get_text() for a in axes[0].texts] == ["src"]
    top = next(ax for ax in axes if ax.get_title().startswith("feed track"))
    circle = next(line for line in top.lines if line.get_label() == "40 deg zenith angle")
    xs, ys = circle.get_xdata(), circle.get_ydata()
    (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
    assert x0 < xs.min() and xs.max() < x1 and y0 < ys.min() and ys.max() < y1
    assert "src" in [a.get_text() for a in top.texts]


def test_rotator_view_has_the_multibeam(plan, monkeypatch):
    pytest.importorskip("matplotlib")
    from fastplan_cli.output.reader import read_plan
    fig = _figure(monkeypatch, plan, "rotator")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["A-B angle (deg)", "A-B rate (arcsec/s)", "multibeam angle (deg)",
                      "multibeam rate (deg/s)"]
    mb = read_plan(plan).topics["/multibeam"]
    y = fig.axes[2].lines[0].get_ydata()
    assert np.allclose(y, np.degrees(mb.columns["angle"]), atol=1e-12)


def test_sky_view_draws_each_maps_beam_centre(mixed_plan, monkeypatch, plan, tmp_path):
    pytest.importorskip("matplotlib")
    from fastplan_cli.output.reader import read_plan
    fig = _figure(monkeypatch, mixed_plan, "sky")
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in shown] == ["onoff-src (onoff): beam centre",
                                               "map (otf): beam centre"]
    feed = read_plan(mixed_plan).topics["/feed"]
    rows = [line for line in shown[1].lines if line.get_label().startswith("row")]
    assert [line.get_label() for line in rows] == ["row 0", "row 1"]
    observe = (feed.columns["observation"] == "map") & (feed.columns["segment"] == "observe")
    drawn = np.concatenate([line.get_ydata() for line in rows])
    assert np.allclose(np.sort(drawn), np.sort(np.degrees(feed.columns["dec"][observe])))
    assert [line.get_label() for line in shown[0].lines][:2] == ["on", "off"]
    monkeypatch.undo()
    r = invoke("plot", plan, "-o", tmp_path / "s.png", "--what", "sky")
    assert r.exit_code == 2 and "the plan has no map to plot on the sky" in r.stderr
    assert not (tmp_path / "s.png").exists()


def test_any_format_matplotlib_writes(plan, tmp_path):
    pytest.importorskip("matplotlib")
    r = invoke("plot", plan, "-o", tmp_path / "f.jpg", "--what", "cables", "-q")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "f.jpg").read_bytes()[:3] == b"\xff\xd8\xff"
    # An unknown suffix is refused before the plan is read (this one does not exist).
    r = invoke("plot", tmp_path / "nope.mcap", "-o", tmp_path / "f.xyz")
    assert r.exit_code == 2
    line = r.stderr.strip()
    assert line.startswith(f"error: {tmp_path / 'f.xyz'}: matplotlib cannot write .xyz; use "
                           "one of ") and len(r.stderr.splitlines()) == 1
    assert all(f".{x}" in line for x in ("png", "pdf", "svg", "jpg", "tif", "webp"))
