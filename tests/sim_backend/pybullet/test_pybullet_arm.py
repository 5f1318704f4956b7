"""Behaviour specific to the PyBullet hybrid arm: sensor, camera geometry, soft physics, truth."""

import numpy as np
import pytest

from hyreach import tip_pose
from hyreach.se3 import inverse, rotation_angle
from sim_backend.config import PyBulletConfig, RigidOnlyConfig
from sim_backend.pybullet.backend import PyBulletArm

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def arm():
    with PyBulletArm(PyBulletConfig()) as a:
        a.reset("open", seed=0)
        yield a


def test_sensor_noise_has_the_specified_spread(arm):
    true = arm.truth.true_tip_pose()
    readings = [arm.read_pose().T_world_tip for _ in range(3000)]
    dp = np.array([T[:3, 3] - true[:3, 3] for T in readings])
    spec = arm.arm.sensor
    np.testing.assert_allclose(dp.mean(axis=0), 0.0, atol=1e-4)
    np.testing.assert_allclose(dp.std(axis=0), spec.position_noise_m, rtol=0.1)
    angles = np.array([rotation_angle(true[:3, :3], T[:3, :3]) for T in readings])
    # the angle of an isotropic Gaussian rotation vector has RMS sqrt(3) sigma
    rms = np.sqrt(np.mean(angles**2))
    assert rms == pytest.approx(np.sqrt(3) * np.radians(spec.orientation_noise_deg), rel=0.1)


def test_camera_pose_and_intrinsics_agree_with_the_render(arm):
    view = arm.capture()
    assert view.rgb.shape == (240, 320, 3) and view.rgb.dtype == np.uint8
    T_true = arm.truth.true_camera_pose()
    # the camera pose handed out is the sensed one: close to the truth, not equal to it
    assert 0 < np.linalg.norm(view.T_world_cam[:3, 3] - T_true[:3, 3]) < 0.01
    frame = arm.truth.render(T_true)
    names = arm.truth.body_names()
    seen = 0
    for name, centre in arm.truth.goal_positions().items():
        p_cam = (inverse(T_true) @ np.r_[centre, 1.0])[:3]
        if p_cam[2] <= 0:
            continue
        u, v, w = view.K @ p_cam
        col, row = round(u / w), round(v / w)
        if 2 <= col < 318 and 2 <= row < 238:
            body = frame.segmentation[row, col]
            if names.get(int(body)) == name:
                seen += 1
                assert (
                    frame.depth[row, col] < p_cam[2]
                )  # the visible surface is in front of the centre
                assert frame.depth[row, col] > p_cam[2] - 0.06
    assert seen >= 2  # in `open` several goals are in view from home and land where projected


def test_the_soft_segment_sags_under_gravity_unlike_the_cc_model(arm):
    arm.actuate(HOME)
    model = tip_pose(HOME, arm.arm)[0][:3, 3]
    sim = arm.truth.true_tip_pose()[:3, 3]
    assert sim[2] < model[2] - 0.005  # the tip hangs lower than the straight CC model


def test_pressure_bends_the_simulated_segment_like_the_model(arm):
    u = HOME.copy()
    u[6] = 100.0
    rep = arm.actuate(u)
    assert rep.settled
    sim = arm.truth.true_tip_pose()[:3, 3]
    model = tip_pose(u, arm.arm)[0][:3, 3]
    straight = tip_pose(HOME, arm.arm)[0][:3, 3]
    assert np.linalg.norm(sim - straight) > 0.08  # a large bend
    assert np.linalg.norm(sim - model) < 0.05  # in the direction and size the CC model predicts
    arm.actuate(HOME)


def test_contacts_are_reported_by_link_kind(arm):
    assert arm.truth.contacts().rigid == ()
    u = HOME.copy()
    u[1] += 0.8  # shoulder down: the tip is pressed onto the table
    arm.actuate(u)
    c = arm.truth.contacts()
    assert "table" in c.soft and c.soft_links >= 1
    arm.actuate(HOME)
    assert arm.truth.contacts().soft == ()


def test_rigid_only_does_not_bend():
    with PyBulletArm(RigidOnlyConfig()) as a:
        a.reset("open", seed=0)
        before = a.truth.true_tip_pose()
        u = HOME.copy()
        u[6] = 100.0
        rep = a.actuate(u)
        assert rep.clipped[6] and rep.applied[6] == 0.0
        np.testing.assert_allclose(a.truth.true_tip_pose()[:3, 3], before[:3, 3], atol=1e-3)
        # the rigid link reaches where the straight model says
        np.testing.assert_allclose(before[:3, 3], tip_pose(HOME, a.arm)[0][:3, 3], atol=5e-3)
