"""The plot's reduction: the same curves streamed in any batches as from a plan in memory, and
a min/max envelope that keeps every peak when it bins."""

import numpy as np
import pytest

from fastplan_cli.output.reader import PlanStream, read_plan
from fastplan_cli.report import plot


@pytest.fixture
def plan(short_plan):
    return short_plan


def _streamed(path, batch, bins=plot.BINS):
    curves = plot.Curves(bins)
    for b in PlanStream(path, batch=batch):
        curves.add(b)
    return curves


def _state(env):
    return (env.t, env.n, np.array(env.lo).tolist(), np.array(env.hi).tolist(), env.first,
            env.last, env.width)


@pytest.mark.parametrize("bins", [plot.BINS, 10])
def test_streamed_curves_equal_the_in_memory_ones(plan, bins):
    whole = plot.Curves(bins).add(read_plan(plan).topics)
    for batch in (4096, 7, 1):
        streamed = _streamed(plan, batch, bins)
        for name in ("feed", "cables", "ab"):
            assert _state(getattr(streamed, name)) == _state(getattr(whole, name)), (name, batch)


def test_the_envelope_keeps_every_peak():
    rng = np.random.default_rng(3)
    n = 10_007
    t = np.arange(n, dtype=np.int64) * 100_000_000
    v = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    v[1234, 0] = 1e3          # one spike
    env = plot.Envelope(bins=50)
    for k in range(0, n, 333):
        env.add(t[k:k + 333], v[k:k + 333], list(range(k, min(n, k + 333))))
    assert len(env.t) <= 100 and sum(env.n) == n and env.width > 1
    tt, y = env.curve(0)
    assert y.max() == 1e3 and y.min() == v[:, 0].min()
    assert np.all(np.diff(tt) >= 0) and tt[0] == t[0]
    _, y1 = env.curve(1)
    assert (y1.min(), y1.max()) == (v[:, 1].min(), v[:, 1].max())
    # Each bin keeps its first sample and the last sample is kept.
    starts = np.cumsum([0] + env.n[:-1])
    assert env.first == starts.tolist() and env.last == n - 1


def test_a_short_plan_keeps_every_sample(plan):
    curves = _streamed(plan, 4096)
    feed = read_plan(plan).topics["/feed"]
    t, speed = curves.feed.curve(0)
    assert t.tolist() == feed.t_ns.tolist()
    assert np.array_equal(speed, np.linalg.norm(feed.vector("velocity"), axis=1))
