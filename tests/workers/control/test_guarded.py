"""The guarded final approach on the simulated arm: it advances past a stand-off goal in free
space, and stops on the object it meets (contact read from the pose sensor only; the truth
scores)."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from hyreach import DEFAULT_ARM
from hyreach.approach import approach_candidates
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.control.evaluate import make_goals, random_goal_actuations
from workers.control.executor import Executor, ExecutorConfig
from workers.control.guarded import GuardedApproach
from workers.control.policy import Pose2ActPolicy
from workers.control.sweep import SweepSpec
from workers.planning.planner import plan_path
from workers.planning.problem import PlannerSettings

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def test_settings_are_bounded():
    with pytest.raises(ValidationError, match="depth_m"):
        GuardedApproach(depth_m=0.2)
    with pytest.raises(ValidationError, match="stall_share"):
        GuardedApproach(stall_share=1.5)


def test_advances_in_free_space_without_reporting_contact(arm):
    policy = Pose2ActPolicy.load()
    arm.actuate(HOME)
    goal = make_goals(arm, random_goal_actuations(SweepSpec(), 8, seed=21), HOME, limit=1)[0]
    arm.actuate(HOME)
    cfg = ExecutorConfig(approach=GuardedApproach(depth_m=0.015))
    result = Executor(arm, policy, cfg).run([goal.T_world_tip])
    last = result.waypoints[-1]
    assert not last.contact
    assert last.advanced_m > 0.008  # most of the way: nothing is in the way
    assert any(t.note.startswith("approach") for t in last.trace)


def test_stops_on_the_object_it_meets():
    """A plan to 1 cm off the apple (true grid: the test isolates execution), then the guarded
    approach: it ends on contact, touching the apple without pressing into it."""
    from sim_backend.pybullet.backend import PyBulletArm

    inst = instantiate(load_scene("open"), 5)
    grid = ground_truth_grid(inst)
    apple = inst.goal("red apple")
    centre = np.asarray(apple.shape.position, float)
    radius = float(apple.shape.radius)
    cands = approach_candidates(grid, centre, radius, np.array([0.0, 0.0, 0.3]), standoff=0.01)
    plan = plan_path(grid, DEFAULT_ARM, HOME, cands, PlannerSettings(time_budget=4.0))
    with PyBulletArm() as sim:
        sim.reset(inst.scene, 5)
        cfg = ExecutorConfig(approach=GuardedApproach(depth_m=0.03))
        result = Executor(sim, Pose2ActPolicy.load(), cfg).run(
            list(plan.tip_poses[1:]), actuations=plan.waypoints[1:]
        )
        last = result.waypoints[-1]
        assert sim.truth is not None
        snap = sim.truth.snapshot("red apple")
    assert last.contact, last
    assert last.advanced_m < 0.025  # it stopped before the full depth: the apple was there
    assert -0.006 < snap.surface_distance_m < 0.006, snap.surface_distance_m
