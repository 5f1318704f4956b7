"""Pose encodings and the four input formats (the paper's Table V) build the right sizes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hyreach.se3 import axis_angle_to_matrix, transform
from workers.control.features import InputFormat, build_input, pose_vector, relative_vector

from .conftest import toy_dataset


def _pose(rv, p):
    return transform(axis_angle_to_matrix(np.asarray(rv, float)), np.asarray(p, float))


@pytest.mark.parametrize(
    ("fmt", "dim"),
    [("current+relative", 18), ("goal", 9), ("current+goal", 18), ("relative", 9)],
)
def test_formats_have_documented_sizes(fmt, dim):
    T = np.stack([_pose([0.1, 0.2, 0.3], [0.5, 0, 0.3])] * 4)
    assert InputFormat(fmt).dim == dim
    assert build_input(fmt, T, T).shape == (4, dim)
    assert build_input(fmt, torch.as_tensor(T), torch.as_tensor(T)).shape == (4, dim)


def test_relative_of_same_pose_is_identity_and_goal_is_recoverable():
    a, b = _pose([0.3, -0.2, 1.0], [0.4, 0.1, 0.2]), _pose([-0.5, 0.4, 0.2], [0.6, -0.1, 0.1])
    np.testing.assert_allclose(relative_vector(a, a), [0, 0, 0, 1, 0, 0, 0, 1, 0], atol=1e-12)
    rel = relative_vector(a, b)
    np.testing.assert_allclose(a[:3, 3] + rel[:3], b[:3, 3])
    c0, c1 = rel[3:6], rel[6:9]
    R_rel = np.stack([c0, c1, np.cross(c0, c1)], axis=1)
    np.testing.assert_allclose(R_rel @ a[:3, :3], b[:3, :3], atol=1e-12)


def test_numpy_and_torch_agree():
    T = toy_dataset(8).T_sensed
    for fmt in InputFormat:
        x_np = build_input(fmt, T[:4], T[4:])
        x_t = build_input(fmt, torch.as_tensor(T[:4]), torch.as_tensor(T[4:])).numpy()
        np.testing.assert_allclose(x_np, x_t, atol=1e-12)
    assert pose_vector(T).shape == (8, 9)
