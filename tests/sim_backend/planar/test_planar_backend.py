"""The planar pymunk backend: kinematics against hyreach's model, soft-segment physics, the
9-actuation interface and the lifecycle of `ArmBackend`."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from pydantic import ValidationError

from hyreach.arm_description import ArmDescription, SensorSpec
from hyreach.backbone import tip_pose
from hyreach.errors import BackendError, ConfigError, LimitError, NotSupportedError
from hyreach.rigid_fk import rigid_fk, soft_base_frames
from hyreach.scene.schema import Box, Capsule, Cylinder, GoalObject, Scene, Sphere
from hyreach.se3 import rotation_angle
from sim_backend.planar import PlanarBackend, PlanarConfig
from sim_backend.planar.geometry import planar_geometry, rot2
from sim_backend.planar.sections import section
from sim_backend.protocol import ArmBackend, SimulatorTruth

PI = math.pi
PAN, W2, W3 = PI, -PI / 2, -PI / 2
PLANE_Y = 0.1333  # UR5e d4
EXACT_ARM = ArmDescription(sensor=SensorSpec(position_noise_m=0.0, orientation_noise_deg=0.0))
DOWN = (-PI / 2, PI / 2, -PI / 2)  # tool pointing down
BACKWARD = (-PI / 2, PI / 2, 0.0)  # horizontal, soft segment pointing towards -x
FORWARD = (0.0, 0.0, PI)  # horizontal and low, soft segment pointing towards +x


def u_of(q3: tuple[float, float, float], p: tuple[float, float, float] = (0, 0, 0)) -> np.ndarray:
    return np.array([PAN, *q3, W2, W3, *p], dtype=float)


def scene_of(*objects: Box | Cylinder | Sphere | Capsule, home: np.ndarray | None = None) -> Scene:
    far = Sphere(name="far apple", position=(0.0, -1.0, 0.5), radius=0.03)  # off the plane
    goal = GoalObject(name="far apple", category="apple", colour="red", shape=far)
    home = u_of(DOWN) if home is None else home
    return Scene(name="planar_test", objects=objects, goals=(goal,), home=tuple(home))


@pytest.fixture(scope="module")
def weightless() -> PlanarBackend:
    """No gravity, no sensor noise, a tight settling threshold: the straight segment is exact."""
    backend = PlanarBackend(PlanarConfig(arm=EXACT_ARM, gravity=0.0, settle_velocity=0.002))
    backend.reset(scene_of())
    return backend


@pytest.fixture(scope="module")
def heavy() -> PlanarBackend:
    backend = PlanarBackend(PlanarConfig(arm=EXACT_ARM, settle_velocity=0.005))
    backend.reset(scene_of())
    return backend


# configuration and the plane --------------------------------------------------------------


def test_config_imports_without_pymunk() -> None:
    code = (
        "import sys, sim_backend.config, sim_backend.planar.config, sim_backend.planar; "
        "assert 'pymunk' not in sys.modules, 'pymunk imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_config_validates() -> None:
    assert PlanarConfig().type == "planar"
    with pytest.raises(ValidationError, match="wrist_2"):
        PlanarConfig(wrist_2=0.0)
    with pytest.raises(ValidationError):
        PlanarConfig(n_links=5)
    with pytest.raises(ValidationError):
        PlanarConfig(unknown=1)  # type: ignore[call-arg]


def test_fixed_joints_keep_the_flange_axis_in_the_plane() -> None:
    rng = np.random.default_rng(0)
    q = np.zeros((64, 6))
    q[:, 0], q[:, 4], q[:, 5] = PAN, W2, W3
    q[:, 1:4] = rng.uniform(-PI, PI, (64, 3))
    frames = rigid_fk(q, EXACT_ARM)
    soft = soft_base_frames(frames[:, -1], EXACT_ARM)
    np.testing.assert_allclose(
        frames[:, 1:4, :3, 2], np.tile([0.0, 1.0, 0.0], (64, 3, 1)), atol=1e-12
    )
    np.testing.assert_allclose(soft[:, 1, 2], 0.0, atol=1e-12)  # tangent has no y part
    np.testing.assert_allclose(soft[:, 1, 0], 0.0, atol=1e-12)  # chamber 1 is in the plane
    np.testing.assert_allclose(frames[:, 4:, 1, 3], PLANE_Y, atol=1e-12)
    np.testing.assert_allclose(soft[:, 1, 3], PLANE_Y, atol=1e-12)
    with pytest.raises(ConfigError, match="wrist_2"):
        planar_geometry(EXACT_ARM, PAN, 0.0, W3)


def test_planar_kinematics_equal_the_dh_model() -> None:
    geo = planar_geometry(EXACT_ARM, PAN, W2, W3)
    assert geo.offset == pytest.approx(PLANE_Y)
    rng = np.random.default_rng(1)
    for q3 in rng.uniform(-PI, PI, (20, 3)):
        angles, pivots = geo.body_poses(q3)
        p_base = pivots[2] + rot2(angles[2]) @ (geo.soft_base - geo.pivots[2])
        T_model = soft_base_frames(rigid_fk(u_of(tuple(q3))[None, :6], EXACT_ARM)[:, -1], EXACT_ARM)
        np.testing.assert_allclose(geo.pose_3d(p_base, angles[2]), T_model[0], atol=1e-12)


def test_backend_tip_equals_model_fk_at_zero_pressure(weightless: PlanarBackend) -> None:
    for q3 in [(-1.2, 1.9, -2.0), BACKWARD, (-2.0, 1.2, 0.6)]:
        u = u_of(q3)
        report = weightless.actuate(u)
        assert report.settled and not report.any_clipped
        T_model = tip_pose(u, EXACT_ARM)[0]
        T_sim = weightless.true_tip_pose()
        assert np.linalg.norm(T_sim[:3, 3] - T_model[:3, 3]) < 1.5e-3
        assert rotation_angle(T_sim[:3, :3], T_model[:3, :3]) < 0.01
        np.testing.assert_allclose(report.pose.T_world_tip, T_sim, atol=1e-12)  # noise-free arm
        np.testing.assert_allclose(weightless.joint_state().positions, u[:6], atol=1e-12)


# soft segment physics ---------------------------------------------------------------------


def test_gravity_sags_the_horizontal_tip(heavy: PlanarBackend) -> None:
    u = u_of(BACKWARD)
    assert heavy.actuate(u).settled
    p_sim, p_cc = heavy.true_tip_pose()[:3, 3], tip_pose(u, EXACT_ARM)[0, :3, 3]
    assert p_cc[2] - p_sim[2] > 0.01  # at least 1 cm below the straight CC model
    assert p_sim[1] == pytest.approx(PLANE_Y, abs=1e-9)
    backbone = heavy.soft_backbone()
    assert np.all(np.diff(backbone[:, 2]) < 1e-6)  # drooping all along


def _chamber_1_world(u: np.ndarray) -> np.ndarray:
    T = soft_base_frames(rigid_fk(u[None, :6], EXACT_ARM)[:, -1], EXACT_ARM)[0]
    angle = math.radians(EXACT_ARM.soft.chamber_angles_deg[0])
    return T[:3, :3] @ np.array([math.cos(angle), math.sin(angle), 0.0])


def test_bending_goes_away_from_the_pressurised_chamber(weightless: PlanarBackend) -> None:
    straight = u_of(BACKWARD)
    weightless.actuate(straight)
    p0 = weightless.true_tip_pose()[:3, 3]
    c1 = _chamber_1_world(straight)
    for p, sign in [((60.0, 0.0, 0.0), -1.0), ((0.0, 60.0, 60.0), 1.0)]:
        u = u_of(BACKWARD, p)
        assert weightless.actuate(u).settled
        d_sim = weightless.true_tip_pose()[:3, 3] - p0
        d_cc = tip_pose(u, EXACT_ARM)[0, :3, 3] - tip_pose(straight, EXACT_ARM)[0, :3, 3]
        assert sign * (d_sim @ c1) > 0.03  # chamber 1 pressurised: away; 2 and 3: towards it
        assert abs(d_sim[1]) < 1e-9  # in-plane
        assert d_sim @ d_cc > 0.95 * np.linalg.norm(d_sim) * np.linalg.norm(d_cc)


def test_out_of_plane_bending_has_no_effect(weightless: PlanarBackend) -> None:
    weightless.actuate(u_of(BACKWARD, (0.0, 40.0, 40.0)))  # in-plane only
    a = weightless.true_tip_pose()
    weightless.actuate(u_of(BACKWARD, (0.0, 80.0, 0.0)))  # same in-plane part, plus out-of-plane
    b = weightless.true_tip_pose()
    np.testing.assert_allclose(a, b, atol=2e-3)


def test_obstacle_stops_the_segment() -> None:
    config = PlanarConfig(arm=EXACT_ARM)
    home = u_of(FORWARD)
    bend_down = u_of(FORWARD, (100.0, 0.0, 0.0))  # chamber 1 is on top
    top = 0.2  # the segment runs along z = 0.262 from x = 0.957 to 1.157
    shelf = Box(name="shelf", position=(1.12, PLANE_Y, top - 0.02), size=(0.38, 0.3, 0.04))
    with PlanarBackend(config) as free:
        free.reset(scene_of(home=home))
        free.actuate(bend_down)
        assert free.true_tip_pose()[2, 3] < top - 0.03  # without the shelf the tip goes below it
    with PlanarBackend(config) as blocked:
        blocked.reset(scene_of(shelf, home=home))
        assert blocked.contacts().soft == ()
        report = blocked.actuate(bend_down)
        assert report.settled
        radius = EXACT_ARM.soft.radius
        assert blocked.soft_backbone()[:, 2].min() > top + radius - 2e-3
        contacts = blocked.contacts()
        assert contacts.soft == ("shelf",) and contacts.soft_links >= 1
        assert contacts.rigid == ()


def test_sections_of_primitives() -> None:
    geo = planar_geometry(EXACT_ARM, PAN, W2, W3)
    box = section(Box(name="b", position=(0.5, PLANE_Y, 0.2), size=(0.2, 0.1, 0.4)), geo)
    assert box is not None and box.radius == 0
    np.testing.assert_allclose(box.points.min(axis=0), [0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(box.points.max(axis=0), [0.6, 0.4], atol=1e-12)
    ball = section(Sphere(name="s", position=(0.5, PLANE_Y + 0.03, 0.2), radius=0.05), geo)
    assert ball is not None and ball.radius == pytest.approx(0.04)
    rod = Capsule(name="c", position=(0.5, 0.0, 0.2), rpy=(PI / 2, 0, 0), radius=0.02, length=1)
    cut = section(rod, geo)  # axis along world y: a disc of the full radius
    assert cut is not None
    np.testing.assert_allclose(np.linalg.norm(cut.points - [0.5, 0.2], axis=1).max(), 0.02)
    post = section(Cylinder(name="p", position=(0.5, PLANE_Y, 0.1), radius=0.03, length=0.2), geo)
    assert post is not None and post.points[:, 1].max() == pytest.approx(0.2)
    assert section(Box(name="off", position=(0.5, 0.5, 0.2), size=(0.1, 0.1, 0.1)), geo) is None


# the 9-actuation interface ----------------------------------------------------------------


def test_clipping_reports_fixed_joints_and_over_pressure(weightless: PlanarBackend) -> None:
    u = u_of(DOWN, (150.0, -5.0, 20.0))
    u[0], u[4], u[5] = 0.3, 0.0, 1.0  # out-of-plane joints asked to move
    report = weightless.actuate(u)
    np.testing.assert_array_equal(report.requested, u)
    expected = u_of(DOWN, (100.0, 0.0, 20.0))
    np.testing.assert_allclose(report.applied, expected)
    assert report.clipped.tolist() == [True, False, False, False, True, True, True, True, False]
    np.testing.assert_allclose(weightless.joint_state().pressures, [100.0, 0.0, 20.0])
    info = weightless.describe()
    assert info.lower[0] == info.upper[0] == PAN and info.lower[4] == info.upper[4] == W2


@pytest.mark.parametrize("bad", [np.zeros(8), np.zeros((3, 3)), [0.0] * 8 + [math.nan],
                                 [0.0] * 8 + [math.inf], ["a"] * 9])  # fmt: skip
def test_malformed_actuation_raises_before_anything_moves(weightless: PlanarBackend,
                                                          bad: object) -> None:  # fmt: skip
    before, t0 = weightless.joint_state(), weightless.read_pose().stamp
    with pytest.raises(LimitError):
        weightless.actuate(bad)  # type: ignore[arg-type]
    assert weightless.read_pose().stamp == t0
    np.testing.assert_array_equal(weightless.joint_state().positions, before.positions)


def test_settles_within_the_budget_and_reports_exhaustion() -> None:
    with PlanarBackend(PlanarConfig(arm=EXACT_ARM)) as backend:
        backend.reset(scene_of())
        u = u_of((-1.0, 1.2, -1.8), (30.0, 0.0, 0.0))
        report = backend.actuate(u)
        cfg = backend.config
        assert report.settled and not report.stopped
        assert cfg.settle_steps <= report.steps < cfg.max_steps
        assert report.sim_time == pytest.approx(report.steps * cfg.time_step)
        assert np.all(backend.joint_state().velocities == 0.0)
        again = backend.actuate(u)  # already there: settles as soon as the calm window is full
        assert again.settled and again.steps <= cfg.settle_steps + 5
    with PlanarBackend(PlanarConfig(arm=EXACT_ARM, max_steps=30)) as short:
        short.reset(scene_of())
        report = short.actuate(u_of((0.5, 0.5, 0.5)))
        assert not report.settled and report.steps == 30


def test_stop_from_another_thread() -> None:
    with PlanarBackend(PlanarConfig(arm=EXACT_ARM, max_steps=20000)) as backend:
        backend.reset(scene_of())
        start = backend.joint_state().positions[1]
        target = u_of((PI, PI / 2, -PI / 2))  # a 3/2 pi swing: about 1.5 s simulated
        result: dict[str, object] = {}
        worker = threading.Thread(target=lambda: result.setdefault("r", backend.actuate(target)))
        worker.start()
        deadline = time.monotonic() + 5.0
        while backend.joint_state().positions[1] == start and time.monotonic() < deadline:
            time.sleep(0.001)
        backend.stop()
        worker.join(5.0)
        report = result["r"]
        assert report.stopped and not report.settled  # type: ignore[attr-defined]
        q = backend.joint_state().positions[1]
        assert start < q < PI
        assert backend.actuate(u_of(DOWN)).settled  # a later command runs normally


# lifecycle --------------------------------------------------------------------------------


def test_lifecycle_and_capabilities() -> None:
    backend = PlanarBackend()
    assert isinstance(backend, ArmBackend) and isinstance(backend, SimulatorTruth)
    info = backend.describe()
    assert info.kind == "planar" and "soft_segment" in info.capabilities
    assert "capture" not in info.capabilities
    assert info.lower.shape == info.upper.shape == (9,)
    for call in (lambda: backend.actuate(u_of(DOWN)), backend.read_pose, backend.joint_state):
        with pytest.raises(BackendError, match="reset"):
            call()
    with pytest.raises(NotSupportedError, match="no camera"):
        backend.capture()
    with backend as b:
        pose = b.reset(scene_of(), seed=3)
        assert pose.T_world_tip.shape == (4, 4)
        assert abs(pose.position[1] - PLANE_Y) < 0.01  # noisy, on the plane
    backend.close()  # idempotent
    with pytest.raises(BackendError, match="closed"):
        backend.read_pose()
    assert backend.describe().kind == "planar"


def test_sensor_noise_is_seeded() -> None:
    def readings(seed: int) -> np.ndarray:
        with PlanarBackend() as backend:
            backend.reset(scene_of(), seed=seed)
            return np.array([backend.read_pose().T_world_tip for _ in range(3)])

    a, b, c = readings(5), readings(5), readings(6)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    spread = np.linalg.norm(a[:, :3, 3] - a[:, :3, 3].mean(axis=0), axis=1)
    assert 0 < spread.max() < 0.01


def test_reset_with_a_builtin_scene() -> None:
    pytest.importorskip("sim_backend.scenes")
    with PlanarBackend(PlanarConfig(arm=EXACT_ARM)) as backend:
        pose = backend.reset("obstacle", seed=1)
        assert pose.position[1] == pytest.approx(PLANE_Y)
        assert backend.contacts().rigid == ()
        assert set(backend.goal_positions()) == {"red apple", "blue mug", "orange"}
        assert backend.joint_state().positions[0] == PAN  # home's shoulder_pan clipped


def test_tip_touching_a_goal_is_reported() -> None:
    apple = Sphere(name="apple", position=(1.14, PLANE_Y, 0.2), radius=0.04)  # under the tip
    goal = GoalObject(name="apple", category="apple", colour="red", shape=apple)
    scene = Scene(name="touch", goals=(goal,), home=tuple(u_of(FORWARD)))
    with PlanarBackend(PlanarConfig(arm=EXACT_ARM)) as backend:
        backend.reset(scene)
        assert backend.actuate(u_of(FORWARD, (40.0, 0.0, 0.0))).settled
        contacts = backend.contacts()
        assert contacts.tip_goals == ("apple",) and contacts.rigid == ()
        np.testing.assert_allclose(backend.goal_positions()["apple"], apple.position)
