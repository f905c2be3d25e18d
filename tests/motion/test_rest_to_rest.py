"""The closed-form rest-to-rest duration that the path-speed search uses against the general
minimum-time solver (which it replaces there only to compare durations)."""

import numpy as np

from fastplan_cli.motion.minimum import reachable_durations
from fastplan_cli.motion.path import rest_to_rest_time
from fastplan_cli.motion.profile import Limits, State


def test_rest_to_rest_time_matches_the_solver():
    rng = np.random.default_rng(9)
    for _ in range(200):
        d = 10 ** rng.uniform(-4, 2.5)
        lim = Limits(10 ** rng.uniform(-2, 0), 10 ** rng.uniform(-3, -0.5),
                     10 ** rng.uniform(-4, -1))
        ref = reachable_durations(State(0.0, 0.0, 0.0), State(d, 0.0, 0.0), lim).t_min
        assert abs(rest_to_rest_time(d, lim) - ref) <= 1e-12 * ref


def test_rest_to_rest_time_of_no_move_is_zero():
    assert rest_to_rest_time(0.0, Limits(0.4, 0.025, 0.005)) == 0.0
