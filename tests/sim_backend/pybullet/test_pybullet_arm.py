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


def _tracked(arm: PyBulletArm, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """The rigid joint angles (K, 6) at every physics step of the move from `a` to `b` (9,),
    and whether it settled."""
    arm.actuate(a)
    seen = []
    step = arm._control_step

    def recording(pb, m):
        seen.append(arm.joint_state().positions)
        return step(pb, m)

    arm._control_step = recording
    try:
        report = arm.actuate(b)
    finally:
        del arm._control_step
    return np.array(seen), report.settled


@pytest.mark.parametrize("profile", ["target", "min-jerk"])
def test_how_far_a_small_move_strays_from_the_straight_joint_space_line(profile):
    """A small move (4 degrees of shoulder, a plan's step): under `min-jerk` setpoints (the
    default) no joint strays 2 mrad from the straight line to the target (what the planner
    checks) nor goes past it; driven at the target alone (`target`) the shoulder overshoots by
    more than 20 mrad (measured 55: the forearm 4 cm off the line)."""
    from hyreach.arm_description import N_JOINTS

    a = HOME.copy()
    b = a + np.array([0.017, 0.073, -0.047, -0.008, 0.007, -0.008, 0, 0, 0])
    with PyBulletArm(PyBulletConfig(joint_profile=profile)) as arm:
        arm.reset("open", seed=0)
        seen, settled = _tracked(arm, a, b)
    q0, d = seen[0], b[:N_JOINTS] - seen[0]
    share = np.clip((seen - q0) @ d / (d @ d), 0.0, None)
    off = np.abs(seen - (q0 + np.minimum(share, 1.0)[:, None] * d)).max()
    past = (share.max() - 1.0) * np.abs(d).max()  # rad beyond the target, largest joint
    assert settled
    if profile == "min-jerk":
        assert off < 2e-3 and past < 2e-3
    else:
        assert max(off, past) > 20e-3


def test_a_move_takes_what_its_speed_and_acceleration_limits_allow():
    from sim_backend.pybullet.backend import PEAK_SPEED, min_jerk, move_duration

    v = np.full(6, 3.0)
    small, big = np.r_[0.07, np.zeros(5)], np.r_[3.0, np.zeros(5)]
    assert move_duration(small, v, 10.0) == pytest.approx(np.sqrt(5.7735 * 0.07 / 10.0), rel=1e-3)
    assert move_duration(big, v, 100.0) == pytest.approx(PEAK_SPEED * 1.0)  # speed-limited
    assert min_jerk(0.0) == (0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0)
    assert min_jerk(0.5)[0] == pytest.approx(0.5) and min_jerk(0.5)[1] == pytest.approx(PEAK_SPEED)
