"""Shared fixtures for the planner tests: grids and goal candidates from the built-in scenes."""

import numpy as np
import pytest

from hyreach.approach import approach_candidates
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.planning.problem import HOME, GoalCandidate

APPROACHES = (
    (1, 0, 0),
    (0.7, 0, -0.7),
    (0.5, 0, -0.87),
    (0, 0, -1),
    (0.7, 0.7, -0.3),
    (0.7, -0.7, -0.3),
)


def candidates_for(goal) -> list[GoalCandidate]:
    """Approach candidates touching a goal object's surface, from several directions."""
    c = np.asarray(goal.shape.position)
    r = getattr(goal.shape, "radius", None) or max(getattr(goal.shape, "size", (0.05,))) / 2
    out = []
    for a in APPROACHES:
        a = np.asarray(a, float) / np.linalg.norm(a)
        out.append(
            GoalCandidate(
                position=tuple(c - a * (r + 0.005)),
                approach=tuple(a),
                target=tuple(c),
                target_radius=float(r),
            )
        )
    return out


def free_candidates(grid, goal) -> list[GoalCandidate]:
    """Candidates from directions with a free line to the goal object (as perception gives)."""
    c = np.asarray(goal.shape.position)
    r = getattr(goal.shape, "radius", None) or max(getattr(goal.shape, "size", (0.05,))) / 2
    return approach_candidates(grid, c, float(r), towards=np.array([0.3, 0.0, 0.5]))


@pytest.fixture(scope="session")
def scene_grids():
    """(instance, ground-truth grid) for every built-in scene at seed 0."""
    out = {}
    for name in ("open", "obstacle", "clutter", "holes"):
        inst = instantiate(load_scene(name), 0)
        out[name] = (inst, ground_truth_grid(inst))
    return out


@pytest.fixture()
def home() -> np.ndarray:
    return np.asarray(HOME, dtype=float)
