"""One perception run in the open scene, shared by the goal and worker tests."""

import numpy as np
import pytest

from sim_backend.pybullet.backend import PyBulletArm
from workers.perception.pipeline import perceive

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="session")
def open_run():
    """(perception run for "the red apple" in `open`, true goal centres by name)."""
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        run = perceive(arm, "the red apple", HOME, max_rounds=0)
        truth = {k: np.asarray(v) for k, v in arm.truth.goal_positions().items()}
    return run, truth
