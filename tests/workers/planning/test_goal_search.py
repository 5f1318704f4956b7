"""Goal configurations: every returned configuration is feasible and reaches its candidate
within tolerance (property), tilted tangents stay inside the cone, and the carve margin lets the
soft tip touch a goal object reconstructed larger than its estimate."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.approach import approach_candidates
from hyreach.backbone import tip_pose
from hyreach.occupancy import OccupancyGrid
from hyreach.scene.schema import Box, Sphere
from sim_backend.ground_truth_grid import voxelise
from workers.planning.goal_region import region_goals
from workers.planning.goal_search import candidate_errors, goal_configurations, tilted
from workers.planning.planner import make_checker, plan_path, planning_bounds, target_balls
from workers.planning.problem import HOME, GoalCandidate, PlannerSettings, PlanningError

TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
APPLE = Sphere(name="apple", position=(0.72, 0.02, 0.16), radius=0.032)
LEAVES = [
    Box(name="leaf1", position=(0.66, 0.02, 0.22), size=(0.09, 0.06, 0.004)),
    Box(name="leaf2", position=(0.70, -0.06, 0.15), size=(0.05, 0.004, 0.09)),
    Box(name="leaf3", position=(0.70, 0.11, 0.17), size=(0.06, 0.004, 0.08)),
]
GRID = voxelise([TABLE, APPLE, *LEAVES])


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 10_000),
    standoff=st.floats(-0.004, 0.012),
    angle_tol=st.floats(0.2, 0.8),
    pos_tol=st.floats(0.003, 0.02),
)
def test_every_goal_configuration_is_feasible_and_within_tolerance(
    seed, standoff, angle_tol, pos_tol
):
    start = np.asarray(HOME, float)
    base = approach_candidates(GRID, np.asarray(APPLE.position), APPLE.radius, standoff=standoff)
    cands = [
        c.model_copy(update={"angle_tolerance": angle_tol, "position_tolerance": pos_tol})
        for c in base
    ]
    s = PlannerSettings(seed=seed)
    checker = make_checker(GRID, DEFAULT_ARM, s, target_balls(cands, s.carve_margin))
    lower, upper = planning_bounds(DEFAULT_ARM, start, s)
    rng = np.random.default_rng(seed)
    try:
        goals, owner = goal_configurations(checker, DEFAULT_ARM, start, cands, lower, upper, s, rng)
    except PlanningError as exc:
        assert exc.reason == "no_goal_configuration"
        return
    assert len(goals) == len(owner) > 0
    assert checker.feasible(goals).all()
    assert np.all(goals >= lower - 1e-9) and np.all(goals <= upper + 1e-9)
    extra, parent = region_goals(cands)
    for u, ci in zip(goals, owner, strict=True):
        # its candidate, or a goal of the region around the candidate's object
        options = [cands[ci]] + [g for g, p in zip(extra, parent, strict=True) if p == ci]
        errs = [candidate_errors(DEFAULT_ARM, u[None], g) for g in options]
        assert any(pe[0] <= pos_tol + 1e-9 and ae[0] <= angle_tol + 1e-9 for pe, ae in errs)


@settings(max_examples=50, deadline=None)
@given(
    a=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1),
    angle=st.floats(0.0, 1.2),
    azimuth=st.floats(0.0, 6.3),
)
def test_tilted_directions_are_unit_and_at_the_angle(a, angle, azimuth):
    d = tilted(np.asarray(a), np.array([angle]), np.array([azimuth]))[0]
    a = np.asarray(a) / np.linalg.norm(a)
    assert abs(np.linalg.norm(d) - 1) < 1e-9
    assert abs(np.arccos(np.clip(d @ a, -1, 1)) - angle) < 1e-6


def test_carve_margin_lets_the_tip_touch_an_underestimated_object():
    """The candidate says radius 2 cm for an apple of 3.2 cm (a perception estimate short of
    the surface): the touch candidate's tip lies inside the apple's voxels. With no margin the
    soft tip would be inside a blocked voxel; the default margin carves it."""
    grid = voxelise([TABLE, APPLE])
    c = np.asarray(APPLE.position)
    a = np.array([1.0, 0.0, -0.3]) / np.linalg.norm([1.0, 0.0, -0.3])
    cand = GoalCandidate(
        position=tuple(c - a * 0.024), approach=tuple(a), target=tuple(c), target_radius=0.02
    )
    start = np.asarray(HOME, float)
    with pytest.raises(PlanningError) as err:
        plan_path(grid, DEFAULT_ARM, start, [cand], PlannerSettings(carve_margin=0.0))
    assert err.value.reason == "no_goal_configuration"
    plan = plan_path(grid, DEFAULT_ARM, start, [cand], PlannerSettings())
    tip = plan.tip_poses[-1, :3, 3]
    assert np.linalg.norm(tip - np.asarray(cand.position)) <= cand.position_tolerance + 1e-6
    assert plan.rigid_hits.sum() == 0


def test_a_preferred_region_ranks_its_solutions_first():
    """A box around one goal configuration found without a region: with it preferred, some
    solutions lie inside it, and within each candidate those inside come first."""
    start = np.asarray(HOME, float)
    cands = approach_candidates(GRID, np.asarray(APPLE.position), APPLE.radius, standoff=0.01)
    s = PlannerSettings()
    checker = make_checker(GRID, DEFAULT_ARM, s, target_balls(cands, s.carve_margin))
    lower, upper = planning_bounds(DEFAULT_ARM, start, s)
    goals, _ = goal_configurations(
        checker, DEFAULT_ARM, start, cands, lower, upper, s, np.random.default_rng(0)
    )
    box = (goals[-1] - np.r_[[0.3] * 6, [30.0] * 3], goals[-1] + np.r_[[0.3] * 6, [30.0] * 3])
    box = (np.maximum(box[0], lower), np.minimum(box[1], upper))
    s2 = PlannerSettings(goal_region=(tuple(box[0]), tuple(box[1])))
    goals2, owner2 = goal_configurations(
        checker, DEFAULT_ARM, start, cands, lower, upper, s2, np.random.default_rng(0)
    )
    inside = np.all((goals2 >= box[0]) & (goals2 <= box[1]), axis=1)
    assert inside.any()
    for ci in np.unique(owner2):
        flags = inside[owner2 == ci]
        assert np.all(flags[:-1] >= flags[1:])  # True before False
    assert checker.feasible(goals2).all()


def test_a_reversed_goal_region_is_refused():
    lo, hi = (0.0,) * 9, (1.0,) * 9
    PlannerSettings(goal_region=(lo, hi))
    with pytest.raises(ValueError, match="goal_region"):
        PlannerSettings(goal_region=(hi, lo))


def test_a_goal_whose_own_directions_are_blocked_is_reached_from_another():
    """A wall of leaves right in front of the apple blocks the one candidate's approach for the
    wrist; the region search finds a goal configuration from another direction, at the same
    stand-off, and the failure cause is named when even that is impossible."""
    wall = Box(name="wall", position=(0.64, 0.02, 0.16), size=(0.01, 0.3, 0.3))
    grid = voxelise([TABLE, APPLE, wall])
    c = np.asarray(APPLE.position)
    a = np.array([1.0, 0.0, 0.0])  # straight through the wall
    cand = GoalCandidate(
        position=tuple(c - a * (APPLE.radius + 0.01)),
        approach=tuple(a),
        target=tuple(c),
        target_radius=APPLE.radius,
    )
    start = np.asarray(HOME, float)
    s = PlannerSettings()
    checker = make_checker(grid, DEFAULT_ARM, s, target_balls([cand], s.carve_margin))
    lower, upper = planning_bounds(DEFAULT_ARM, start, s)
    goals, owner = goal_configurations(
        checker, DEFAULT_ARM, start, [cand], lower, upper, s, np.random.default_rng(1)
    )
    assert checker.feasible(goals).all() and set(owner.tolist()) == {0}
    tips = tip_pose(goals, DEFAULT_ARM)
    gap = np.linalg.norm(tips[:, :3, 3] - c, axis=1) - APPLE.radius
    assert np.all(np.abs(gap - 0.01) <= cand.position_tolerance + 1e-6)
    assert np.all(tips[:, 0, 2] < 0.9)  # not along the blocked direction


def test_the_failure_names_its_cause():
    start = np.asarray(HOME, float)
    s = PlannerSettings()
    bounds = planning_bounds(DEFAULT_ARM, start, s)
    far = GoalCandidate(position=(1.15, 0.6, 0.95), approach=(1.0, 0.0, 0.0))  # 1.5 m away
    with pytest.raises(PlanningError, match="IK found nothing"):
        goal_configurations(
            make_checker(GRID, DEFAULT_ARM, s), DEFAULT_ARM, start, [far], *bounds, s,
            np.random.default_rng(0),
        )  # fmt: skip
    unseen = voxelise([TABLE, APPLE]).states.copy()
    unseen[unseen == 1] = 0  # nothing observed: every rigid link is in unknown space
    blind = OccupancyGrid(unseen, GRID.origin, GRID.voxel)
    cands = approach_candidates(GRID, np.asarray(APPLE.position), APPLE.radius, standoff=0.01)
    with pytest.raises(PlanningError, match="blocked by unknown space") as err:
        goal_configurations(
            make_checker(blind, DEFAULT_ARM, s),
            DEFAULT_ARM,
            start,
            cands,
            *bounds,
            s,
            np.random.default_rng(0),
        )
    assert err.value.look_at is not None
