"""The generated URDF against hyreach's forward kinematics, in PyBullet itself."""

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from hyreach import DEFAULT_ARM, rigid_fk, tip_pose
from hyreach.rigid_fk import soft_base_frames
from hyreach.se3 import quat_to_matrix, rot_z
from sim_backend.config import SoftPhysics
from sim_backend.pybullet.urdf import build_urdf


@pytest.fixture(scope="module", params=[False, True], ids=["hybrid", "rigid-only"])
def loaded(request, tmp_path_factory):
    text, layout = build_urdf(DEFAULT_ARM, SoftPhysics(), rigid_only=request.param)
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    path.write_text(text)
    pb = BulletClient(pybullet.DIRECT)
    body = pb.loadURDF(str(path), useFixedBase=True)
    names = {pb.getJointInfo(body, j)[1].decode(): j for j in range(pb.getNumJoints(body))}
    links = {pb.getJointInfo(body, j)[12].decode(): j for j in range(pb.getNumJoints(body))}
    yield pb, body, layout, names, links
    pb.disconnect()


def _link_pose(pb, body, index):
    st = pb.getLinkState(body, index, computeForwardKinematics=True)
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(st[5]))
    T[:3, 3] = st[4]
    return T


def test_link_frames_match_dh_fk(loaded):
    pb, body, layout, names, links = loaded
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(DEFAULT_ARM.actuation_lower[:6], DEFAULT_ARM.actuation_upper[:6])
        for name, v in zip(layout.rigid_joints, q, strict=True):
            pb.resetJointState(body, names[name], float(v))
        frames = rigid_fk(q[None], DEFAULT_ARM)[0]
        for i in range(6):
            # link_{i+1} is DH frame i turned by joint i+1 about its z axis
            want = frames[i].copy()
            want[:3, :3] = frames[i][:3, :3] @ rot_z(q[i])
            np.testing.assert_allclose(
                _link_pose(pb, body, links[f"link_{i + 1}"]), want, atol=1e-5
            )
        np.testing.assert_allclose(_link_pose(pb, body, links["flange"]), frames[6], atol=1e-5)
        soft_base = soft_base_frames(frames[6:7], DEFAULT_ARM)[0]
        mount = _link_pose(pb, body, links["mount"])
        np.testing.assert_allclose(
            mount[:3, 3] + mount[:3, 2] * DEFAULT_ARM.rigid.mount_length,
            soft_base[:3, 3],
            atol=1e-5,
        )


def test_straight_chain_tip_matches_model_tip(loaded):
    pb, body, layout, names, links = loaded
    q = np.array([2.6, -2.1, 2.3, -2.8, -1.1, 0.3])
    for name, v in zip(layout.rigid_joints, q, strict=True):
        pb.resetJointState(body, names[name], float(v))
    for name in layout.soft_joints:
        pb.resetJointState(body, names[name], 0.0)
    want = tip_pose(np.r_[q, 0, 0, 0], DEFAULT_ARM)[0]
    np.testing.assert_allclose(_link_pose(pb, body, links["tip"]), want, atol=1e-5)


def test_limits_are_in_the_urdf(loaded):
    pb, body, layout, names, _ = loaded
    for name, spec in zip(layout.rigid_joints, DEFAULT_ARM.rigid.joints, strict=True):
        info = pb.getJointInfo(body, names[name])
        assert info[8] == pytest.approx(spec.lower) and info[9] == pytest.approx(spec.upper)
        assert info[11] == pytest.approx(spec.max_velocity)


def test_soft_chain_alternates_axes():
    _, layout = build_urdf(DEFAULT_ARM, SoftPhysics(n_links=12))
    assert len(layout.soft_joints) == 12
    assert layout.soft_joint_axes == tuple(k % 2 for k in range(12))
