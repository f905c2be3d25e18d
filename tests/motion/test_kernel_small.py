"""integrate() takes a Python-float path for a few profiles; it gives numpy's numbers exactly."""

import numpy as np
import pytest

from fastplan_cli.motion import _kernel as K


@pytest.mark.parametrize("n", [1, 2, 7, 16])
def test_small_integrate_is_bit_identical_to_numpy(n, monkeypatch):
    rng = np.random.default_rng(n)
    for _ in range(200):
        d = np.abs(rng.normal(size=(n, 5))) * rng.choice([0.0, 1.0, 10.0], size=(n, 5))
        j = rng.choice([-1.0, 0.0, 1.0], size=(n, 5)) * 0.003
        p0, v0, a0 = rng.normal(), rng.normal(size=n) * 0.1, rng.normal(size=n) * 0.01
        small = K.integrate(p0, v0, a0, d, j)
        with monkeypatch.context() as m:
            m.setattr(K, "_SMALL", -1)
            ref = K.integrate(p0, v0, a0, d, j)
        for x, y in zip(small, ref):
            assert x.shape == y.shape and np.array_equal(x, y)
