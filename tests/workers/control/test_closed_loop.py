"""The committed checkpoint loads and reaches random reachable goals in the simulated arm,
closed loop on the sensed pose (truth only scores)."""

from __future__ import annotations

import numpy as np
import pytest

from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from workers.control.evaluate import evaluate, make_goals, random_goal_actuations, summarise
from workers.control.executor import Executor
from workers.control.policy import DEFAULT_CHECKPOINT, Pose2ActPolicy
from workers.control.sweep import SweepSpec

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def test_committed_checkpoint_is_complete_and_small():
    assert DEFAULT_CHECKPOINT.stat().st_size < 4e6
    policy = Pose2ActPolicy.load()
    assert policy.net.config.n_linear == 20
    assert str(policy.input_format) == "current+relative"
    assert {"train_config", "history", "metrics", "split", "dataset"} <= set(policy.info)


def test_reaches_random_goals_closed_loop(arm):
    policy = Pose2ActPolicy.load()
    goals = make_goals(arm, random_goal_actuations(SweepSpec(), 8, seed=123), HOME, limit=3)
    assert len(goals) == 3
    trials = evaluate(arm, policy, goals, HOME)
    s = summarise(trials)
    closed = [t.closed_cm for t in trials]
    assert s["init_cm"]["median"] > 5.0  # goals are not trivially close
    assert max(closed) < 1.0, closed  # cm, scored from truth
    assert s["reached_sensed"] == 3


def test_stop_halts_execution(arm):
    policy = Pose2ActPolicy.load()
    arm.actuate(HOME)
    goal = make_goals(arm, random_goal_actuations(SweepSpec(), 4, seed=5), HOME, limit=1)[0]
    ex = Executor(arm, policy)
    seen = []

    def halt_after_first(res):
        seen.append(res.index)
        ex.stop()

    result = ex.run([goal.T_world_tip, goal.T_world_tip], on_waypoint=halt_after_first)
    assert result.stopped and seen == [0] and len(result.waypoints) == 1


def test_feedforward_follows_the_planned_configurations(arm):
    """With the planner's actuations, every waypoint's planned configuration is what the arm
    is commanded (its joints end there: the body takes the planned shape), and the network
    closes the loop on the last one."""
    policy = Pose2ActPolicy.load()
    arm.actuate(HOME)
    u_goal = make_goals(arm, random_goal_actuations(SweepSpec(), 8, seed=11), HOME, limit=1)[0]
    arm.actuate(HOME)
    path = HOME + np.linspace(0.0, 1.0, 6)[1:, None] * (u_goal.actuation - HOME)
    tips = tip_pose(path, DEFAULT_ARM)  # the planner's model tip poses of its configurations
    result = Executor(arm, policy).run(list(tips), actuations=path)
    for w, u in zip(result.waypoints[:-1], path[:-1], strict=True):
        applied = w.trace[-1].applied
        assert np.allclose(applied, u, atol=1e-9), (applied, u)  # commanded exactly
        assert w.trace[-1].note.startswith("feedforward")
    last = result.waypoints[-1]
    assert last.reached and last.position_error_m <= 0.003  # sensed, against the model pose
    js = arm.joint_state()
    assert np.abs(js.positions - path[-1][:6]).max() < 0.35  # stayed near the planned posture


def test_feedforward_refuses_mismatched_actuations(arm):
    policy = Pose2ActPolicy.load()
    T = arm.read_pose().T_world_tip
    with pytest.raises(ValueError, match="actuations"):
        Executor(arm, policy).run([T, T], actuations=np.zeros((3, 9)))
    with pytest.raises(ValueError, match="finite"):
        Executor(arm, policy).run([T], actuations=np.full((1, 9), np.nan))
