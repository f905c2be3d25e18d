"""Hypothesis settings for the motion tests.

Two profiles, chosen by the environment variable HYPOTHESIS_PROFILE:

- ``ci`` (default): a few hundred examples per property, deterministic, well under a minute;
- ``full``: 10 000 random admissible cases per property (the fuzz run)::

      HYPOTHESIS_PROFILE=full /work/venv/bin/python -m pytest tests/motion -q

They are registered as ``motion-ci`` / ``motion-full`` and applied per test (``MOTION``), so
the top-level conftest's global profile for other packages is left alone.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("motion-ci", max_examples=150, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.filter_too_much])
settings.register_profile("motion-full", max_examples=10_000, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.filter_too_much])

FULL = os.environ.get("HYPOTHESIS_PROFILE", "ci") == "full"
MOTION = settings.get_profile("motion-full" if FULL else "motion-ci")
# The path form searches its speed bound (a dozen solves per example) and synchronisation plans
# up to four axes, so in the ci profile they run fewer examples; the full profile runs all.
MOTION_SLOW = MOTION if FULL else settings(MOTION, max_examples=30)
