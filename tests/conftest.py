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

from examples import GROUP, Examples, once, plan_mixed, read_examples


@_pytest.fixture(scope="session")
def shared_dir(tmp_path_factory, worker_id):
    """A directory that the pytest-xdist workers of this run share (the session's own when
    there are none)."""
    if worker_id == "master":
        return tmp_path_factory.mktemp("shared")
    shared = tmp_path_factory.getbasetemp().parent / "shared"
    shared.mkdir(exist_ok=True)
    return shared


@_pytest.fixture(scope="session")
def examples(shared_dir):
    """The bundled examples planned into the run's shared directory (tests/examples.py)."""
    return Examples(shared_dir)


@_pytest.fixture(scope="session")
def example_plan(examples):
    """``example_plan(name)``: the MCAP path of the bundled example ``name``, planned once per
    test run (1 Hz, golden IERS excerpt) into a directory the pytest-xdist workers share;
    treat it as read-only."""
    return examples.path


@_pytest.fixture(scope="session")
def example_build(examples):
    """``example_build(name)``: ``planner.build_plan``'s (plan, resolved) of the bundled example
    ``name``, the very planning that ``example_plan(name)`` wrote; treat it as read-only."""
    return examples.built


@_pytest.fixture(scope="session")
def mixed_plan(shared_dir):
    """The MCAP path of tests/examples.py's MIXED_REQUEST (on/off, park, two-row map at 1 Hz),
    planned once per test run; treat it as read-only."""
    return plan_mixed(shared_dir)


@_pytest.fixture(scope="session")
def short_plan(shared_dir):
    """The MCAP path of tests/test_cli.py's ``short_track()`` (a 2-minute track of the Crab at
    1 Hz) as ``fastplan plan`` writes it, planned once per test run; treat it as read-only."""
    from fastplan_cli.app import run_plan
    from test_cli import short_track

    def make(out):
        where = shared_dir / "short"
        where.mkdir(exist_ok=True)
        run_plan(short_track(where), out, None, None, None)

    return once(shared_dir, "short-track.mcap", make)


@_pytest.fixture(scope="session")
def example_data(example_plan):
    """``example_data(name)``: the example's plan read back with tests/planio.py (cached)."""
    return read_examples(example_plan)


EXAMPLE_FIXTURES = {"example_plan", "example_build", "example_data"}


def _module_fixtures(item) -> bool:
    """Whether ``item`` uses a module- or class-scoped fixture (a plan made for the module)."""
    info = getattr(item, "_fixtureinfo", None)
    defs = getattr(info, "name2fixturedefs", {}) if info is not None else {}
    return any(d[-1].scope in ("module", "class") for d in defs.values() if d)


def pytest_collection_modifyitems(config, items):
    # pytest-xdist groups (--dist loadgroup), each run by one worker, so that what the tests
    # share is made once: the tests of the bundled examples (the worker that plans an example
    # keeps the planner's result, example_build, and reads the file back once, example_data),
    # and per module the tests that share a module's fixture. The scheduler hands out the
    # largest groups first, then the other tests one by one.
    for item in items:
        if EXAMPLE_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(_pytest.mark.xdist_group(GROUP))
        elif _module_fixtures(item):
            item.add_marker(_pytest.mark.xdist_group(item.nodeid.split("::")[0]))


# --------------------------------------------------------------------------------------------
# The pose-rule cache (fastplan_cli/input/rule_cache.py): never the user's own directory. A
# fresh directory per run, shared by its pytest-xdist workers (so that the first plan with rule:
# optimal builds it, once per run), or $FASTPLAN_TEST_CACHE_DIR to keep one between runs.

import atexit as _atexit
import shutil as _shutil
import tempfile as _tempfile

if os.environ.get("FASTPLAN_TEST_CACHE_DIR"):
    os.environ["FASTPLAN_CACHE_DIR"] = os.environ["FASTPLAN_TEST_CACHE_DIR"]
elif os.environ.get("_FASTPLAN_TEST_RUN_CACHE"):
    # A pytest-xdist worker: the directory of the process that started it (which removes it).
    os.environ["FASTPLAN_CACHE_DIR"] = os.environ["_FASTPLAN_TEST_RUN_CACHE"]
else:
    _cache = _tempfile.mkdtemp(prefix="fastplan-test-cache-")
    os.environ["FASTPLAN_CACHE_DIR"] = os.environ["_FASTPLAN_TEST_RUN_CACHE"] = _cache
    _atexit.register(_shutil.rmtree, _cache, True)
