"""Shared test setup: hypothesis profiles (``HYPOTHESIS_PROFILE=ci`` by default, ``full`` for
the long fuzz runs), and no network for astropy."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("full", max_examples=10_000, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

try:
    from astropy.utils import iers as _iers

    _iers.conf.auto_download = False
    _iers.conf.auto_max_age = None
except ImportError:  # astropy is a test extra; tests that need it import it themselves
    pass



# --------------------------------------------------------------------------------------------
# The bundled examples, each planned once per test run (see tests/examples.py).

import pytest as _pytest

from examples import plan_examples, plan_mixed, read_examples


@_pytest.fixture(scope="session")
def example_plan(tmp_path_factory, worker_id):
    """``example_plan(name)``: the MCAP path of the bundled example ``name``, planned once per
    test run (1 Hz, golden IERS excerpt) into a directory the pytest-xdist workers share;
    treat it as read-only."""
    if worker_id == "master":
        return plan_examples(tmp_path_factory.mktemp("examples"))
    shared = tmp_path_factory.getbasetemp().parent / "examples"
    shared.mkdir(exist_ok=True)
    return plan_examples(shared)


@_pytest.fixture(scope="session")
def mixed_plan(tmp_path_factory):
    """The MCAP path of tests/examples.py's MIXED_REQUEST (on/off, park, two-row map at 1 Hz),
    planned once per session; treat it as read-only."""
    return plan_mixed(tmp_path_factory.mktemp("mixed"))


@_pytest.fixture(scope="session")
def example_data(example_plan):
    """``example_data(name)``: the example's plan read back with tests/planio.py (cached)."""
    return read_examples(example_plan)


# --------------------------------------------------------------------------------------------
# The pose-rule cache (fastplan_cli/input/rule_cache.py): never the user's own directory. A
# fresh directory per run (so the first plan with rule: optimal builds it, once), or
# $FASTPLAN_TEST_CACHE_DIR to keep one between runs.

import atexit as _atexit
import shutil as _shutil
import tempfile as _tempfile

if os.environ.get("FASTPLAN_TEST_CACHE_DIR"):
    os.environ["FASTPLAN_CACHE_DIR"] = os.environ["FASTPLAN_TEST_CACHE_DIR"]
else:
    _cache = _tempfile.mkdtemp(prefix="fastplan-test-cache-")
    os.environ["FASTPLAN_CACHE_DIR"] = _cache
    _atexit.register(_shutil.rmtree, _cache, True)
