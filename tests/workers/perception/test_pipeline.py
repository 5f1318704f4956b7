"""The in-process perception stage: bounded exploration and a clear 'not found'."""

import numpy as np
import pytest

from sim_backend.pybullet.backend import PyBulletArm
from workers.perception.detection.query import QueryError
from workers.perception.exploration import initial_viewpoints
from workers.perception.pipeline import perceive

from .conftest import HOME


def test_an_absent_goal_ends_not_found_after_bounded_exploration():
    with PyBulletArm() as arm:
        arm.reset("open", 1)
        run = perceive(arm, "the purple grape", HOME, max_rounds=1, nbv_count=3)
        back = arm.read_pose().T_world_tip[:3, 3]
        home_tip = arm.actuate(HOME).pose.T_world_tip[:3, 3]
    n0 = len(initial_viewpoints(HOME, arm.arm))
    assert not run.reply.found and run.reply.target is None and not run.reply.candidates
    assert run.rounds == 1 and n0 < len(run.views) <= n0 + 3
    assert np.linalg.norm(back - home_tip) < 0.01  # the arm is back home


def test_a_malformed_goal_fails_before_anything_moves():
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        before = arm.read_pose().T_world_tip[:3, 3]
        with pytest.raises(QueryError):
            perceive(arm, "", HOME)
        assert np.linalg.norm(arm.read_pose().T_world_tip[:3, 3] - before) < 0.01
