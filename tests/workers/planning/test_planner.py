"""Planning end to end on ground-truth grids: feasibility of every returned configuration,
determinism, clean failures and clear errors."""

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from hyreach import DEFAULT_ARM, LimitError, tip_pose
from hyreach.occupancy import FREE, OCCUPIED, OccupancyGrid
from hyreach.scene.schema import Box, GoalObject, Sphere
from sim_backend.ground_truth_grid import voxelise
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible, path_cost
from workers.planning.planner import metric_weights, plan_path, target_balls
from workers.planning.problem import HOME, GoalCandidate, PlannerSettings, PlanningError

from .conftest import candidates_for, free_candidates

TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))


def _dense_recheck(plan, grid, cands, s: PlannerSettings) -> None:
    """Every configuration along the returned path, at a quarter of the planner's edge
    resolution, satisfies rigid = 0 and soft <= tau."""
    checker = FeasibilityChecker(
        grid, DEFAULT_ARM, tau=s.tau, mode=s.soft_contact, carve=target_balls(cands)
    )
    w = metric_weights(DEFAULT_ARM, s)
    wp = plan.waypoints
    ok = edges_feasible(checker, wp[:-1], wp[1:], w, s.edge_resolution / 4)
    assert ok.all()
    res = checker.check(wp)
    assert (res.rigid_hits == 0).all() and (res.soft_hits <= s.tau).all()


@pytest.mark.parametrize("scene", ["open", "obstacle", "clutter", "holes"])
def test_plans_reach_every_builtin_goal_feasibly(scene, scene_grids, home):
    inst, grid = scene_grids[scene]
    s = PlannerSettings(seed=1, time_budget=5.0)
    solved = 0
    for goal in inst.goals:
        cands = free_candidates(grid, goal)
        try:
            plan = plan_path(grid, DEFAULT_ARM, home, cands, s)
        except PlanningError:
            continue
        solved += 1
        np.testing.assert_allclose(plan.waypoints[0], home)
        reached = cands[plan.goal_index]
        tip = tip_pose(plan.waypoints[-1], DEFAULT_ARM)[0]
        assert (
            np.linalg.norm(tip[:3, 3] - np.asarray(reached.position)) <= reached.position_tolerance
        )
        assert plan.cost <= plan.raw_cost + 1e-9
        np.testing.assert_allclose(plan.tip_poses, tip_pose(plan.waypoints, DEFAULT_ARM))
        _dense_recheck(plan, grid, cands, s)
    assert solved >= len(inst.goals) - 1  # at most one goal per scene may have no approach


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_random_scenes_paths_are_feasible_everywhere(seed):
    rng = np.random.default_rng(seed)
    boxes = [TABLE]
    for k in range(rng.integers(1, 4)):
        c = (rng.uniform(0.6, 0.8), rng.uniform(-0.25, 0.25), rng.uniform(0.05, 0.2))
        size = tuple(rng.uniform(0.04, 0.15, 3))
        boxes.append(Box(name=f"box{k}", position=c, size=size))
    goal_c = np.array([rng.uniform(0.7, 0.85), rng.uniform(-0.2, 0.2), 0.035])
    apple = Sphere(name="apple", position=tuple(goal_c), radius=0.035)
    grid = voxelise([*boxes, apple])
    goal = GoalObject(name="apple", category="apple", colour="red", shape=apple)
    cands = free_candidates(grid, goal) or candidates_for(goal)
    s = PlannerSettings(seed=seed, time_budget=1.5, tau=int(rng.integers(0, 8)))
    try:
        plan = plan_path(grid, DEFAULT_ARM, np.asarray(HOME), cands, s)
    except PlanningError as exc:
        assert exc.reason in ("no_goal_configuration", "budget_exhausted", "start_infeasible")
        return
    _dense_recheck(plan, grid, cands, s)


def test_same_seed_same_path(scene_grids, home):
    inst, grid = scene_grids["obstacle"]
    cands = free_candidates(grid, inst.goals[2])
    s = PlannerSettings(seed=7)
    a = plan_path(grid, DEFAULT_ARM, home, cands, s)
    b = plan_path(grid, DEFAULT_ARM, home, cands, s)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)


def test_an_enclosed_goal_fails_cleanly_within_budget(home):
    apple = Sphere(name="apple", position=(0.78, 0.0, 0.2), radius=0.035)
    shell = [TABLE]
    for axis in range(3):
        for side in (-1, 1):
            c = np.array(apple.position)
            c[axis] += side * 0.08
            size = [0.18, 0.18, 0.18]
            size[axis] = 0.02
            shell.append(Box(name=f"wall{axis}{side}", position=tuple(c), size=tuple(size)))
    grid = voxelise([*shell, apple])
    goal = GoalObject(name="apple", category="apple", colour="red", shape=apple)
    t0 = time.perf_counter()
    with pytest.raises(PlanningError) as err:
        plan_path(grid, DEFAULT_ARM, home, candidates_for(goal), PlannerSettings(time_budget=1.0))
    assert time.perf_counter() - t0 < 5.0
    assert err.value.reason in ("no_goal_configuration", "budget_exhausted")


def test_a_blocked_passage_exhausts_the_budget_with_a_reason(home):
    # a goal configuration exists but the arm cannot get there: the start is boxed in
    grid = OccupancyGrid.empty([-0.45, -0.65, -0.04], [1.2, 0.65, 1.0], 0.01, fill=FREE)
    grid.states[:, :, :4] = OCCUPIED
    tip = tip_pose(np.asarray(HOME), DEFAULT_ARM)[0, :3, 3]
    i, _ = grid.index(tip)
    grid.states[i[0] + 4 : i[0] + 6, i[1] - 30 : i[1] + 30, i[2] - 30 : i[2] + 30] = OCCUPIED
    goal = GoalCandidate(position=(0.8, 0.0, 0.2), approach=(1, 0, 0))
    with pytest.raises(PlanningError) as err:
        plan_path(grid, DEFAULT_ARM, home, [goal], PlannerSettings(time_budget=0.5))
    assert err.value.reason in ("budget_exhausted", "no_goal_configuration", "start_infeasible")
    assert str(err.value)


def test_invalid_requests_get_clear_errors(scene_grids, home):
    _, grid = scene_grids["open"]
    with pytest.raises(ValidationError, match="finite"):
        GoalCandidate(position=(float("nan"), 0.0, 0.1))
    with pytest.raises(ValidationError, match="non-zero"):
        GoalCandidate(position=(0.8, 0.0, 0.1), approach=(0, 0, 0))
    with pytest.raises(ValidationError, match="tau"):
        PlannerSettings(tau=-1)
    with pytest.raises(LimitError, match="tau"):
        plan_path(
            grid,
            DEFAULT_ARM,
            home,
            [GoalCandidate(position=(0.8, 0, 0.1))],
            PlannerSettings(tau=40),
        )
    with pytest.raises(LimitError, match="outside the planning grid"):
        plan_path(grid, DEFAULT_ARM, home, [GoalCandidate(position=(3.0, 0.0, 0.1))])
    with pytest.raises(LimitError, match="reach"):
        plan_path(grid, DEFAULT_ARM, home, [GoalCandidate(position=(1.19, 0.64, 0.99))])
    with pytest.raises(LimitError, match="non-finite"):
        plan_path(grid, DEFAULT_ARM, np.full(9, np.nan), [GoalCandidate(position=(0.8, 0, 0.1))])
    with pytest.raises(LimitError, match="at least one"):
        plan_path(grid, DEFAULT_ARM, home, [])


def test_methods_differ_as_the_paper_describes(scene_grids, home):
    inst, grid = scene_grids["obstacle"]
    goal = inst.goal("red apple")
    cands = free_candidates(grid, goal)
    o_inst, o_grid = scene_grids["open"]
    o_cands = free_candidates(o_grid, o_inst.goal("red apple"))
    rigid = plan_path(o_grid, DEFAULT_ARM, home, o_cands, PlannerSettings(method="rigid-only"))
    assert np.all(rigid.waypoints[:, 6:] == 0.0)  # the Rigid Only arm has no chambers
    blind = plan_path(grid, DEFAULT_ARM, home, cands, PlannerSettings(method="no-shape", seed=2))
    # No-Shape only watches the tip: its straight path sweeps the backbone through the crate
    ours = FeasibilityChecker(grid, DEFAULT_ARM, tau=5, carve=target_balls(cands))
    assert not ours.feasible(blind.waypoints).all()
    assert path_cost(blind.waypoints, metric_weights(DEFAULT_ARM, PlannerSettings())) > 0


def test_a_path_that_touches_nothing_is_preferred_when_one_exists(scene_grids, home):
    """Clutter, seed 0: for a goal with a configuration whose soft segment touches nothing,
    the plan's soft segment touches nothing all the way (tau would allow 6 samples), and the
    path holds under the strict checker (tau 0) all along."""
    inst, grid = scene_grids["clutter"]
    s = PlannerSettings(seed=1, time_budget=5.0)
    strict_plans = 0
    for goal in inst.goals:
        cands = free_candidates(grid, goal)
        try:
            plan = plan_path(grid, DEFAULT_ARM, home, cands, s)
        except PlanningError:
            continue
        checker = FeasibilityChecker(
            grid, DEFAULT_ARM, tau=s.tau, mode=s.soft_contact, carve=target_balls(cands)
        )
        if checker.counts(plan.waypoints[-1:])[1][0] > 0:
            continue  # it ends touching: no clear goal was reached
        strict = checker.with_tau(0)
        w = metric_weights(DEFAULT_ARM, s)
        wp = plan.waypoints
        assert edges_feasible(strict, wp[:-1], wp[1:], w, s.edge_resolution / 4).all()
        assert (plan.soft_hits == 0).all()
        strict_plans += 1
    assert strict_plans >= 1
