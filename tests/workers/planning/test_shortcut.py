"""Shortcutting never lengthens a path and never breaks feasibility."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible, path_cost
from workers.planning.planner import metric_weights
from workers.planning.problem import HOME, PlannerSettings
from workers.planning.shortcut import densify, shortcut


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.integers(0, 100_000))
def test_shortcut_keeps_feasibility_and_never_adds_cost(scene_grids, seed):
    _, grid = scene_grids["obstacle"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, tau=6, motion_margin=0.004)
    w = metric_weights(DEFAULT_ARM, PlannerSettings())
    rng = np.random.default_rng(seed)
    # a random feasible zig-zag walk from home
    path = [np.asarray(HOME, float)]
    for _ in range(40):
        step = np.r_[rng.normal(0, 0.15, 6), rng.normal(0, 8, 3)]
        q = path[-1] + step
        q[6:] = np.clip(q[6:], 0, 100)
        if edges_feasible(checker, path[-1], q, w, 0.02)[0]:
            path.append(q)
    path = np.asarray(path)
    out = shortcut(path, checker, w, 0.02, 40, np.random.default_rng(seed))
    assert path_cost(out, w) <= path_cost(path, w) + 1e-9
    np.testing.assert_array_equal(out[0], path[0])
    np.testing.assert_array_equal(out[-1], path[-1])
    assert edges_feasible(checker, out[:-1], out[1:], w, 0.02).all() if len(out) > 1 else True
    dense = densify(out, w, 0.05)
    assert np.all(np.linalg.norm((dense[1:] - dense[:-1]) * w, axis=1) <= 0.05 + 1e-9)
