"""Planning problems for the planning benchmark: built-in scene instances, their goal objects'
approach candidates, and the inspectable problem `plan_path` solves (checker, bounds, metric,
goal configurations), rebuilt exactly as `workers.planning.planner.plan_path` builds it.

Units: metres, radians, kPa; configurations are (9,) actuations (6 joints, 3 pressures).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hyreach.approach import approach_candidates
from hyreach.arm_description import ArmDescription
from hyreach.occupancy import OccupancyGrid
from hyreach.scene.schema import GoalObject
from hyreach.se3 import Array
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.planning.checker import FeasibilityChecker
from workers.planning.planner import (
    goal_configurations,
    make_checker,
    metric_weights,
    planning_bounds,
    target_balls,
)
from workers.planning.problem import HOME, GoalCandidate, PlannerSettings, PlanningError

SCENES = ("open", "obstacle", "clutter", "holes")
TOWARDS = np.array([0.3, 0.0, 0.5])  # m: candidates are ranked by how directly they face this


def home() -> Array:
    """The benchmark's start configuration (9,) rad/kPa."""
    return np.asarray(HOME, dtype=float)


def goal_radius(goal: GoalObject) -> float:
    """A goal object's radius (m): sphere/cylinder/capsule radius, or half its largest box size."""
    r = getattr(goal.shape, "radius", None)
    if r is None:
        r = max(getattr(goal.shape, "size", (0.05,))) / 2
    return float(r)


def random_configurations(n: int, seed: int, spread: float = 0.8) -> Array:
    """n configurations (n, 9) around HOME: joints +- `spread` rad, pressures uniform 0..100 kPa."""
    rng = np.random.default_rng(seed)
    u = np.tile(home(), (n, 1))
    u[:, :6] += rng.uniform(-spread, spread, (n, 6))
    u[:, 6:] = rng.uniform(0.0, 100.0, (n, 3))
    return u


@dataclass(frozen=True)
class Problem:
    """One planning problem: reach `goal` of instance `seed` of `scene` from HOME."""

    scene: str
    seed: int
    goal: str
    grid: OccupancyGrid
    candidates: list[GoalCandidate]

    @property
    def settings(self) -> PlannerSettings:
        """The default planner settings with the planner seed = the scene instance seed."""
        return PlannerSettings(seed=self.seed)


def problems(scene: str, seeds: range | list[int]) -> Iterator[Problem]:
    """Every goal object of every instance `seeds` of `scene` (ground-truth grids)."""
    for seed in seeds:
        inst = instantiate(load_scene(scene), seed)
        grid = ground_truth_grid(inst)
        for goal in inst.goals:
            cands = approach_candidates(
                grid, np.asarray(goal.shape.position), goal_radius(goal), towards=TOWARDS
            )
            yield Problem(scene, seed, goal.name, grid, cands)


@dataclass(frozen=True)
class Prepared:
    """The problem as `plan_path` builds it before searching: the checker (goal objects carved),
    configuration bounds lower/upper (9,), metric weights w (9,), goal configurations (G, 9)."""

    checker: FeasibilityChecker
    lower: Array
    upper: Array
    w: Array
    goals: Array
    settings: PlannerSettings


def prepare(problem: Problem, arm: ArmDescription) -> Prepared:
    """Rebuild `plan_path`'s problem: same checker (carve, margin), bounds, metric and goal
    configurations (same rng, drawn in the same order). Raises `PlanningError` as it would."""
    s = problem.settings
    start = home()
    if not problem.candidates:
        raise PlanningError("no_goal_configuration", "no approach candidate")
    checker = make_checker(problem.grid, arm, s, target_balls(problem.candidates, s.carve_margin))
    lower, upper = planning_bounds(arm, start, s)
    w = metric_weights(arm, s)
    rng = np.random.default_rng(s.seed)
    if not checker.feasible(start)[0]:
        raise PlanningError("start_infeasible", "the start configuration is in collision")
    goals, _ = goal_configurations(checker, arm, start, problem.candidates, lower, upper, s, rng)
    return Prepared(checker, lower, upper, w, goals, s)
