"""Backbone sampling and the model tip pose."""

import numpy as np
import pytest

from hyreach import DEFAULT_ARM, ArmDescription, BackboneSpec, backbone_points, tip_pose

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def test_shapes_and_split():
    u = np.tile(HOME, (4, 1))
    u[:, 6] = [0, 30, 60, 100]
    bb = backbone_points(u, DEFAULT_ARM)
    assert bb.points.shape == (4, 50, 3)
    assert bb.is_soft.shape == (50,) and bb.is_soft.sum() == 25
    assert bb.radii.shape == (50,) and (bb.radii > 0).all()
    # the rigid part starts at the base, the soft part ends at the tip
    np.testing.assert_allclose(bb.points[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(bb.points[:, -1], tip_pose(u, DEFAULT_ARM)[:, :3, 3], atol=1e-12)


def test_soft_points_are_evenly_spaced_along_the_arc():
    u = HOME.copy()
    u[7] = 80.0
    bb = backbone_points(u, DEFAULT_ARM)
    soft = bb.points[0, bb.is_soft]
    gaps = np.linalg.norm(np.diff(soft, axis=0), axis=1)
    step = DEFAULT_ARM.soft.length / DEFAULT_ARM.backbone.n_soft
    assert np.all(gaps <= step + 1e-12) and np.all(gaps > 0.97 * step)


def test_configurable_counts():
    arm = ArmDescription(backbone=BackboneSpec(n_points=80, n_soft=40))
    assert backbone_points(HOME, arm).points.shape == (1, 80, 3)
    with pytest.raises(ValueError, match="n_soft"):
        BackboneSpec(n_points=10, n_soft=9)


def test_pressure_bends_only_the_soft_part():
    straight = backbone_points(HOME, DEFAULT_ARM)
    u = HOME.copy()
    u[6] = 100.0
    bent = backbone_points(u, DEFAULT_ARM)
    rigid = ~straight.is_soft
    np.testing.assert_allclose(bent.points[0, rigid], straight.points[0, rigid])
    assert np.linalg.norm(bent.points[0, -1] - straight.points[0, -1]) > 0.05
