"""Scoring from the simulator's truth on hand-built situations in a real PyBullet world: the
2 cm boundary measured to the goal's surface, a blocked line of sight, tip-goal contact."""

import numpy as np
import pytest

from hyreach.scene.schema import Scene
from hyreach.scoring import SR_DISTANCE_M, VISIBLE_MIN_PIXELS, sr_2cm, sr_touch
from sim_backend.pybullet.backend import PyBulletArm

R = 0.04  # m, the ball's radius
BALL = np.array([0.2, -0.6, 0.3])  # away from the arm at home
HOME = [2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]
MAT = {"texture": "plain", "color": [0.8, 0.1, 0.1], "texture_scale": 0.1}


def _scene(ball: np.ndarray, wall_s: float | None = None) -> Scene:
    """A ball goal; with `wall_s`, a thin wall across the +x approach, its near face `wall_s`
    (m) in front of the ball's surface."""
    objects = []
    if wall_s is not None:
        x = ball[0] + R + wall_s + 0.001
        objects.append(
            {"type": "box", "name": "wall", "position": [x, ball[1], ball[2]],
             "size": [0.002, 0.1, 0.1], "material": MAT}
        )  # fmt: skip
    return Scene.model_validate(
        {
            "schema_version": 1,
            "name": "hand_built",
            "home": HOME,
            "objects": objects,
            "goals": [
                {
                    "name": "ball",
                    "category": "ball",
                    "colour": "red",
                    "shape": {"type": "sphere", "name": "ball", "position": ball.tolist(),
                              "radius": R, "material": MAT},
                }
            ],
        }
    )  # fmt: skip


def _facing(d: float) -> np.ndarray:
    """T_world_tip (4, 4): the tip `d` m from the ball's surface on its +x side, looking at it."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # z = -x
    T[:3, 3] = BALL + np.array([R + d, 0.0, 0.0])
    return T


@pytest.fixture(scope="module")
def arm():
    a = PyBulletArm()
    yield a
    a.close()


def test_the_2cm_boundary_is_measured_to_the_surface(arm):
    arm.reset(_scene(BALL), 0)
    inside = arm.truth.snapshot("ball", _facing(SR_DISTANCE_M - 0.0005))
    outside = arm.truth.snapshot("ball", _facing(SR_DISTANCE_M + 0.0005))
    assert inside.surface_distance_m == pytest.approx(0.0195, abs=2e-4)
    assert inside.centre_distance_m == pytest.approx(R + 0.0195, abs=2e-4)
    assert inside.visible_pixels >= VISIBLE_MIN_PIXELS and outside.visible
    assert sr_2cm(inside) and not sr_2cm(outside)
    assert not sr_touch(inside)


def test_a_goal_out_of_view_is_not_sr_2cm(arm):
    arm.reset(_scene(BALL), 0)
    T = _facing(0.01)
    T[:3, :3] = T[:3, :3] @ np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # look away
    s = arm.truth.snapshot("ball", T)
    assert s.surface_distance_m == pytest.approx(0.01, abs=2e-4)
    assert s.visible_pixels == 0 and not sr_2cm(s)


def test_at_close_range_a_goal_ahead_is_visible(arm):
    arm.reset(_scene(BALL), 0)
    close = arm.truth.snapshot("ball", _facing(0.003))  # the camera 2 mm inside the ball
    assert close.camera_surface_distance_m < 0 and close.goal_ahead
    assert close.visible and sr_2cm(close)
    T = _facing(0.003)
    T[:3, :3] = T[:3, :3] @ np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # look away
    away = arm.truth.snapshot("ball", T)
    assert away.camera_surface_distance_m < 0.01 and not away.goal_ahead
    assert not away.visible and not sr_2cm(away)


def test_a_blocked_line_of_sight_is_not_sr_2cm(arm):
    arm.reset(_scene(BALL, wall_s=0.0015), 0)
    s = arm.truth.snapshot("ball", _facing(0.0195))
    assert s.surface_distance_m <= SR_DISTANCE_M
    assert s.visible_pixels < VISIBLE_MIN_PIXELS and not sr_2cm(s)


def test_contact_with_the_tip_is_touch(arm):
    arm.reset(_scene(BALL), 0)
    T = arm.truth.true_tip_pose()
    far = arm.truth.snapshot("ball")
    assert not far.tip_contact and not sr_touch(far)
    ball = T[:3, 3] + T[:3, 2] * (R + 0.001)  # 1 mm ahead of the tip, on its axis
    arm.reset(_scene(ball), 0)
    s = arm.truth.snapshot("ball")
    assert s.tip_contact and sr_touch(s)
    assert s.surface_distance_m < 0.01  # the tip point sits inside the segment's last link
    assert s.rigid_now == () and s.tally.rigid_motions == 0
    assert s.tally.soft_motions >= 1 and "ball" in s.tally.soft_objects  # pushed at the reset


def test_a_rigid_contact_names_the_link_and_the_object(arm):
    """A box where the wrist is at home: the tally says which rigid link touched it."""
    from hyreach import DEFAULT_ARM
    from hyreach.backbone import backbone_points

    bb = backbone_points(np.asarray(HOME, float)[None], DEFAULT_ARM)
    wrist = bb.points[0, DEFAULT_ARM.backbone.n_rigid - 3]
    scene = _scene(BALL).model_dump()
    scene["objects"] = [
        {"type": "box", "name": "post", "position": wrist.tolist(), "size": [0.03, 0.03, 0.03],
         "material": MAT}
    ]  # fmt: skip
    arm.reset(Scene.model_validate(scene), 0)
    t = arm.truth.snapshot("ball").tally
    assert t.rigid_motions >= 1 and "post" in t.rigid_objects
    parts = [p for p in t.rigid_parts if p.endswith(":post")]
    assert parts and all(not p.startswith("#") for p in parts), t.rigid_parts  # URDF names
