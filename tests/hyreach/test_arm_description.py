"""Validation of the arm description."""

import math

import pytest
from pydantic import ValidationError

from hyreach import DEFAULT_ARM, CameraSpec, RigidArmSpec
from hyreach.arm_description import DHJoint


def test_defaults_are_the_ur5e_and_b3():
    assert len(DEFAULT_ARM.rigid.joints) == 6
    assert DEFAULT_ARM.soft.length == pytest.approx(0.20)
    assert DEFAULT_ARM.actuation_lower.shape == (9,)
    assert 60 <= DEFAULT_ARM.camera.hfov_deg <= 70
    K = DEFAULT_ARM.camera.K
    assert K[0, 2] == 160 and K[1, 2] == 120 and K[0, 0] == K[1, 1]


def test_bad_joint_limits_name_the_problem():
    with pytest.raises(ValidationError, match="lower < upper"):
        DHJoint(d=0, a=0, alpha=0, lower=1.0, upper=-1.0, max_velocity=1, max_effort=1)


def test_wrong_joint_count_is_refused():
    j = DEFAULT_ARM.rigid.joints[0]
    with pytest.raises(ValidationError, match="exactly 6"):
        RigidArmSpec(joints=(j, j))


def test_unknown_field_is_refused():
    with pytest.raises(ValidationError, match="hfov"):
        CameraSpec(hfov=60)  # type: ignore[call-arg]


def test_vertical_fov_follows_from_horizontal():
    cam = CameraSpec(width=320, height=240, hfov_deg=68)
    assert cam.vfov_deg == pytest.approx(
        math.degrees(2 * math.atan(math.tan(math.radians(34)) * 0.75))
    )
