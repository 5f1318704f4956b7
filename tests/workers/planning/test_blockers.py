"""Where unknown space blocks the goal configurations: the planner's failure says where to
look when, and only when, unknown voxels (not seen obstacles) stand in the rigid links' way."""

import numpy as np
import pytest

from hyreach import DEFAULT_ARM
from hyreach.backbone import rigid_polyline
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from workers.planning.blockers import unknown_hotspot
from workers.planning.checker import FeasibilityChecker
from workers.planning.planner import plan_path
from workers.planning.problem import HOME, GoalCandidate, PlannerSettings, PlanningError

GOAL = GoalCandidate(position=(0.8, 0.0, 0.08), approach=(0.0, 0.0, -1.0))
SLAB = (np.array([0.64, -0.3, 0.2]), np.array([1.1, 0.3, 0.75]))  # where the wrist must be


def _grid(slab_state: int) -> OccupancyGrid:
    grid = OccupancyGrid.empty(
        np.array([-0.45, -0.65, -0.04]), np.array([1.2, 0.65, 1.0]), 0.01, FREE
    )
    grid.states[:, :, :4] = OCCUPIED  # the table
    lo, _ = grid.index(SLAB[0])
    hi, _ = grid.index(SLAB[1])
    grid.states[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = slab_state
    return grid


def _in_slab(p, margin: float = 0.05) -> bool:
    return bool(np.all(p >= SLAB[0] - margin) and np.all(p <= SLAB[1] + margin))


def test_a_goal_blocked_by_unknown_space_fails_saying_where_to_look():
    s = PlannerSettings(time_budget=1.5, seed=1)
    plan_path(_grid(FREE), DEFAULT_ARM, HOME, [GOAL], s)  # seen free: reachable from above
    with pytest.raises(PlanningError) as err:
        plan_path(_grid(UNKNOWN), DEFAULT_ARM, HOME, [GOAL], s)
    assert err.value.reason == "no_goal_configuration"
    assert err.value.look_at is not None and _in_slab(np.asarray(err.value.look_at))
    assert "blocked by unknown space" in str(err.value)


def test_a_goal_blocked_by_seen_obstacles_gives_nowhere_to_look():
    with pytest.raises(PlanningError) as err:
        plan_path(_grid(OCCUPIED), DEFAULT_ARM, HOME, [GOAL], PlannerSettings(time_budget=1.5))
    assert err.value.reason == "no_goal_configuration" and err.value.look_at is None


def test_the_hotspot_is_where_most_configurations_are_blocked():
    grid = _grid(FREE)
    # two unknown blobs: one in the way of every configuration below, one of none
    configs = np.repeat(np.asarray(HOME)[None], 5, axis=0)
    configs[:, 0] += np.linspace(-0.05, 0.05, 5)
    poly = rigid_polyline(configs, DEFAULT_ARM)
    elbow = (0.5 * (poly[:, 2] + poly[:, 3])).mean(axis=0)  # the middle of a link
    i, _ = grid.index(elbow)
    grid.states[i[0] - 3 : i[0] + 4, i[1] - 8 : i[1] + 9, i[2] - 3 : i[2] + 4] = UNKNOWN
    far, _ = grid.index(np.array([1.0, 0.5, 0.8]))
    grid.states[far[0] - 3 : far[0] + 3, far[1] - 3 : far[1] + 3, far[2] - 3 : far[2] + 3] = UNKNOWN
    checker = FeasibilityChecker(grid, DEFAULT_ARM)
    assert not checker.feasible(configs).any()
    spot = unknown_hotspot(checker, configs)
    # blocked samples lie along the link within its clearance need (~8 cm) of the blob
    assert spot is not None and np.linalg.norm(spot - elbow) < 0.12
    assert np.linalg.norm(spot - np.array([1.0, 0.5, 0.8])) > 0.5
    assert unknown_hotspot(FeasibilityChecker(_grid(FREE), DEFAULT_ARM), configs) is None
