"""The planning-on-perception diagnostic on a tiny synthetic case (seconds): the orchestrator
loop plans, the census counts are consistent, the unknown-voxel blame names rigid links, and
the perception cache round-trips."""

import numpy as np

from bench.goal_census import census, unknown_as_free, unknown_blame
from bench.perception_cache import Perceived, load, save
from bench.planning_on_perception import detection_candidates, orchestrate, parse_seeds
from hyreach.occupancy import FREE, UNKNOWN
from hyreach.scene.schema import Box, Sphere
from sim_backend.ground_truth_grid import voxelise
from workers.perception.messages import DetectionReply, Target
from workers.planning.problem import HOME

TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
APPLE = Sphere(name="apple", position=(0.72, 0.0, 0.12), radius=0.032)
START = np.asarray(HOME, float)


def test_parse_seeds():
    assert parse_seeds("0-3,7") == [0, 1, 2, 3, 7]


def test_orchestrate_plans_an_open_apple_and_the_census_agrees():
    grid = voxelise([TABLE, APPLE])
    near, touch = detection_candidates(grid, np.asarray(APPLE.position), APPLE.radius)
    assert near and touch
    out = orchestrate(grid, START, [("standoff", near), ("touch", touch)], time_budget=2.0)
    assert out.planned and out.attempt == 0 and out.set_name == "standoff"
    cen = census(grid, START, near[:2])
    for c in cen.candidates:
        assert 0 <= c.feasible <= c.converged
        assert c.rigid + c.feasible <= c.converged  # rigid hits are never feasible
    assert cen.feasible > 0


def test_unknown_blame_names_links_in_unobserved_space():
    """The grid is unknown everywhere above 30 cm: goal configurations whose wrist is up there
    are blocked only by unknown voxels, all above the apple."""
    grid = voxelise([TABLE, APPLE])
    k = int(np.floor((0.30 - grid.origin[2]) / grid.voxel))
    grid.states[:, :, k:][grid.states[:, :, k:] == FREE] = UNKNOWN
    assert (unknown_as_free(grid).states != UNKNOWN).all()
    near, _ = detection_candidates(grid, np.asarray(APPLE.position), APPLE.radius)
    blame = unknown_blame(grid, START, near[:2])
    assert blame.configs > 0 and blame.by_segment
    assert (blame.voxels[:, 2] >= 0.30 - grid.voxel).all()
    assert "unknown voxels block" in blame.describe()


def test_perception_cache_round_trips(tmp_path):
    grid = voxelise([TABLE, APPLE])
    target = Target(label="apple", position=(0.72, 0.0, 0.12), radius=0.03, confidence=0.9,
                    n_views=3, n_points=40)  # fmt: skip
    near, touch = detection_candidates(grid, np.asarray(target.position), target.radius)
    reply = DetectionReply(found=True, query="the apple", label="apple", target=target,
                           candidates=near, touch=touch)  # fmt: skip
    p = Perceived("synthetic", 3, "apple", START, grid, reply, np.asarray(APPLE.position),
                  APPLE.radius, {"wall_s": 1.0})  # fmt: skip
    save(p, tmp_path)
    q = load("synthetic", 3, tmp_path)
    assert q is not None and q.reply == reply and q.goal == "apple"
    assert np.array_equal(q.grid.states, grid.states) and np.allclose(q.home, START)
    assert abs(q.error_m - np.linalg.norm(np.asarray(target.position) - APPLE.position)) < 1e-12
    assert load("synthetic", 4, tmp_path) is None


def test_truth_inside_tells_a_plan_through_the_table_from_one_onto_the_goal():
    """On the open scene's truth: the tip touching the apple's top is clear (the goal object
    is left out of the truth it is checked against), the tip pushed 4 cm into the table is
    not."""
    from bench.planning_on_perception import truth_inside
    from hyreach import DEFAULT_ARM
    from hyreach.ik import solve_ik
    from sim_backend.scenes import instantiate, load_scene
    from workers.planning.planner import planning_bounds
    from workers.planning.problem import PlannerSettings

    inst = instantiate(load_scene("open"), 0)
    goal = inst.goal("red apple")
    centre, radius = np.asarray(goal.shape.position, float), float(goal.shape.radius)
    empty = DetectionReply(found=False, query="the red apple")
    p = Perceived("open", 0, "red apple", START, voxelise([TABLE]), empty, centre, radius, {})
    lower, upper = planning_bounds(DEFAULT_ARM, START, PlannerSettings())
    seeds = np.repeat(START[None], 8, axis=0) + np.random.default_rng(0).normal(0, 0.2, (8, 9))
    seeds = np.clip(seeds, lower, upper)
    down = np.array([0.0, 0.0, -1.0])
    on_top, pe, _ = solve_ik(
        DEFAULT_ARM, centre + np.array([0.0, 0.0, radius]), down, seeds, lower, upper
    )
    below = centre * np.array([1.0, 1.0, 0.0]) + np.array([0.06, 0.0, -0.04])
    into, pe2, _ = solve_ik(DEFAULT_ARM, below, down, seeds, lower, upper)
    assert pe.min() < 0.005 and pe2.min() < 0.005
    assert truth_inside(p, on_top[[np.argmin(pe)]]) == 0
    assert truth_inside(p, into[[np.argmin(pe2)]]) > 0
