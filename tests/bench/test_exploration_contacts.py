"""The exploration-contacts probe on the real simulator: it reads each move's contacts (with the
backend's own tally arguments) and the soft body's departure from the model."""

import numpy as np

from bench.exploration_contacts import MoveRecord, _move
from sim_backend.pybullet.backend import PyBulletArm

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def test_one_move_is_probed():
    with PyBulletArm() as arm:
        arm.reset("open", 1000)
        rec = MoveRecord("open", 1000, 0, 0, "view")
        applied = _move(arm, HOME + np.r_[0.3, -0.2, 0.2, 0, 0, 0, 0, 0, 0], rec, None)
    assert np.allclose(applied[:6], HOME[:6] + np.array([0.3, -0.2, 0.2, 0, 0, 0]))
    assert rec.rigid_samples == 0 and 0.0 < rec.deviation_m < 0.2  # the body sags off the model
