"""Shared fixtures: a synthetic pose/actuation dataset (a toy smooth map, no simulator) for
fast training tests, and one PyBullet arm per module for the simulator tests."""

from __future__ import annotations

import numpy as np
import pytest

from hyreach.se3 import axis_angle_to_matrix
from workers.control.dataset import PoseActDataset

LO = np.array([2.2, -2.5, 1.0, -3.1, -1.8, -0.3, 0.0, 0.0, 0.0])
HI = np.array([3.3, -0.6, 2.7, -2.0, -0.8, 0.3, 100.0, 100.0, 100.0])


def toy_dataset(n: int, seed: int = 0) -> PoseActDataset:
    """n rows of a smooth invertible toy map actuation -> pose (not the arm, not the CC model:
    only to exercise the training code)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(LO, HI, size=(n, 9))
    z = 2.0 * (u - LO) / (HI - LO) - 1.0
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = 0.3 * z[:, :3] + 0.05 * np.sin(z[:, 3:6]) + 0.02 * z[:, 6:9]
    for i in range(n):
        T[i, :3, :3] = axis_angle_to_matrix(0.6 * z[i, 3:6] + 0.1 * z[i, 6:9])
    meta = {"actuation_lower": LO.tolist(), "actuation_upper": HI.tolist(), "scene": "toy"}
    return PoseActDataset(
        index=np.arange(n),
        requested=u.copy(),
        applied=u,
        joints=u[:, :6].copy(),
        T_sensed=T,
        settled=np.ones(n, bool),
        contact=np.zeros(n, bool),
        meta=meta,
    )


@pytest.fixture(scope="module")
def arm():
    from sim_backend.pybullet.backend import PyBulletArm

    with PyBulletArm() as a:
        a.reset("open", seed=3)
        yield a
