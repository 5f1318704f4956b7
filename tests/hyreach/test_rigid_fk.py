"""Rigid-arm forward kinematics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hyreach import DEFAULT_ARM, rigid_fk


def test_zero_pose_matches_the_published_ur5e_geometry():
    frames = rigid_fk(np.zeros((1, 6)), DEFAULT_ARM)
    assert frames.shape == (1, 7, 4, 4)
    np.testing.assert_allclose(frames[0, 0], np.eye(4))
    # UR5e at all-zero joints: flange at (a2 + a3, -(d4 + d6), d1 - d5)
    np.testing.assert_allclose(frames[0, 6, :3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-9)


@settings(max_examples=30)
@given(arrays(np.float64, (5, 6), elements=st.floats(-6.2, 6.2)))
def test_every_frame_is_a_proper_rigid_transform(q):
    frames = rigid_fk(q, DEFAULT_ARM)
    R = frames[..., :3, :3]
    np.testing.assert_allclose(
        np.einsum("...ji,...jk->...ik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-10
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-10)


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(3)
    q = rng.uniform(-3, 3, (8, 6))
    batch = rigid_fk(q, DEFAULT_ARM)
    for i in range(8):
        np.testing.assert_allclose(batch[i], rigid_fk(q[i : i + 1], DEFAULT_ARM)[0])


def test_wrong_shape_is_rejected():
    with pytest.raises(ValueError, match=r"\(B, 6\)"):
        rigid_fk(np.zeros((2, 5)), DEFAULT_ARM)
