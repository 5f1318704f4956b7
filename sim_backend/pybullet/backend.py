"""The PyBullet emulation of the hybrid arm (headless, DIRECT mode).

The rigid joints are position-controlled. By default (`PyBulletConfig.joint_profile =
"min-jerk"`) each gets a setpoint along the straight joint-space line every physics step (a
minimum-jerk profile within the joints' velocity limits and a peak acceleration), as a UR
controller does: the arm stays on the line the planner checked. `"target"` commands the end
position instead, every joint's speed capped so that all arrive together (about a straight line
in joint space); its PD motors overshoot on the way (the shoulder by 3 degrees on a 4 degree
move, the forearm 4 cm off the line).
The soft segment is a chain of short links (see `sim_backend.pybullet.urdf`) whose joints carry
a stiffening torsional spring, damping and the chambers' bending moment each physics step;
gravity and contacts shape it, so it departs from the constant-curvature model just as hardware
does. The robot-facing methods report only what a real arm would (sensed tip pose with noise,
RGB frames with the camera pose derived from that sensor); the simulator's truth is on
`truth`, for scoring only.
"""

from __future__ import annotations

import contextlib
import hashlib
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from hyreach.actuation import clip_actuation
from hyreach.arm_description import N_JOINTS
from hyreach.errors import BackendError
from hyreach.se3 import Array, axis_angle_to_matrix, quat_to_matrix
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from sim_backend.config import PyBulletConfig
from sim_backend.protocol import CAP_CAPTURE, CAP_SOFT, CAP_TRUTH, SceneRef
from sim_backend.pybullet.camera import camera_from_tip, render
from sim_backend.pybullet.contact_tally import SAMPLE_EVERY, ContactAccumulator, SelfPairs
from sim_backend.pybullet.truth import PyBulletTruth
from sim_backend.pybullet.urdf import ArmLayout, build_urdf
from sim_backend.pybullet.world import WorldBodies, build_world

KPA = 1000.0  # Pa per kPa


def default_cache_dir() -> Path:
    """Where generated URDF, meshes and textures are kept between runs."""
    return Path.home() / ".cache" / "hyreach"


MIN_SPEED_SHARE = 0.02  # of a joint's velocity limit: the least it is allowed, so none stalls
PEAK_SPEED = 1.875  # a minimum-jerk profile's peak speed over its mean speed
PEAK_ACCELERATION = 5.7735  # its peak acceleration over distance / duration^2 (10 / sqrt(3))


def synchronised_speeds(delta: Array, v_max: Array) -> Array:
    """Per-joint speed caps (6,) rad/s for a move by `delta` (6,) rad that make every joint
    arrive together, as a UR controller's `movej` does (the motion is a straight line in joint
    space, what the planner checked), at the slowest joint's velocity limit `v_max` (6,)."""
    duration = float(np.max(np.abs(delta) / v_max))
    if duration <= 0.0:
        return np.asarray(v_max, dtype=float).copy()
    return np.maximum(np.abs(delta) / duration, MIN_SPEED_SHARE * v_max)


def move_duration(delta: Array, v_max: Array, a_max: float) -> float:
    """Seconds for a minimum-jerk move by `delta` (6,) rad that keeps every joint within its
    velocity limit `v_max` (6,) rad/s and the acceleration `a_max` rad/s^2 (the joint that
    needs longest sets it); every joint arrives together."""
    d = np.abs(delta)
    by_speed = PEAK_SPEED * float(np.max(d / v_max))
    by_acceleration = float(np.sqrt(PEAK_ACCELERATION * np.max(d) / a_max))
    return max(by_speed, by_acceleration)


def min_jerk(tau: float) -> tuple[float, float]:
    """Share of the move done, and its rate (1/unit time), at `tau` in [0, 1] of a
    minimum-jerk profile (10 t^3 - 15 t^4 + 6 t^5): at rest at both ends."""
    t = min(max(tau, 0.0), 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t), 30.0 * t * t * (1.0 - t) ** 2


class PyBulletArm:
    """`ArmBackend` on PyBullet. Use `PyBulletArm(RigidOnlyConfig())` for the Rigid Only arm."""

    def __init__(self, config: PyBulletConfig | None = None) -> None:
        self.config = config or PyBulletConfig()
        self.arm = self.config.arm
        self._lower = self.arm.actuation_lower
        self._upper = self.arm.actuation_upper.copy()
        if self.config.rigid_only:
            self._upper[N_JOINTS:] = 0.0  # no chambers: pressures are clipped to zero
        self._cache = Path(self.config.cache_dir) if self.config.cache_dir else default_cache_dir()
        self._stop = threading.Event()
        self._lock = threading.RLock()
        self._pb: Any = None
        self._closed = False
        self._rng = np.random.default_rng(0)
        self._pressures = np.zeros(3)
        self._scene: Any = None
        self.truth: PyBulletTruth | None = None
        self.contact_tally = ContactAccumulator()  # truth, for scoring only

    # -- description ---------------------------------------------------------------------
    def describe(self) -> BackendInfo:
        kind = "rigid-only" if self.config.rigid_only else "pybullet"
        caps = {CAP_CAPTURE, CAP_TRUTH} | (set() if self.config.rigid_only else {CAP_SOFT})
        note = (
            "PyBullet hybrid arm, the soft segment replaced by a rigid link of equal length"
            if self.config.rigid_only
            else f"PyBullet hybrid arm, soft segment of {self.config.soft.n_links} sprung links"
        )
        return BackendInfo(
            kind=kind,
            capabilities=frozenset(caps),
            lower=self._lower.copy(),
            upper=self._upper.copy(),
            note=note,
        )

    # -- lifecycle -----------------------------------------------------------------------
    def _client(self) -> Any:
        if self._closed:
            raise BackendError("this PyBullet arm is closed; create a new backend")
        if self._pb is None:
            self._pb = BulletClient(connection_mode=pybullet.DIRECT)
        return self._pb

    def _require_reset(self) -> Any:
        if self._closed:
            raise BackendError("this PyBullet arm is closed; create a new backend")
        if self._scene is None:
            raise BackendError("call reset(scene, seed) before driving the arm")
        return self._pb

    def _urdf_path(self) -> tuple[Path, ArmLayout]:
        text, layout = build_urdf(self.arm, self.config.soft, self.config.rigid_only)
        digest = hashlib.sha1(text.encode()).hexdigest()[:16]
        path = self._cache / f"hyreach_arm_{digest}.urdf"
        if not path.exists():
            self._cache.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{threading.get_ident()}.tmp")
            tmp.write_text(text)
            tmp.replace(path)
        return path, layout

    def reset(self, scene: SceneRef, seed: int = 0) -> TipPose:
        from sim_backend.scenes import instantiate, load_scene

        loaded = load_scene(scene)  # raises SceneError before anything changes
        inst = instantiate(loaded, seed)
        with self._lock:
            pb = self._client()
            pb.resetSimulation()
            pb.setGravity(0, 0, -9.81)
            pb.setTimeStep(self.config.time_step)
            pb.setPhysicsEngineParameter(numSolverIterations=50)
            urdf, layout = self._urdf_path()
            self._arm_id = pb.loadURDF(
                str(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE
            )
            self._index_joints(pb, layout)
            goals = {g.name: g.shape for g in inst.goals}
            self._bodies: WorldBodies = build_world(
                pb, inst.obstacles, goals, self._cache / "assets", seed
            )
            self._scene = inst
            self._rng = np.random.default_rng(
                self.config.sensor_seed if self.config.sensor_seed is not None else seed
            )
            home = clip_actuation(np.asarray(inst.scene.home), self._lower, self._upper).applied
            for j, q in zip(self._rigid_idx, home[:N_JOINTS], strict=True):
                pb.resetJointState(self._arm_id, j, float(q), 0.0)
            for j in self._soft_idx:
                pb.resetJointState(self._arm_id, j, 0.0, 0.0)
                pb.setJointMotorControl2(self._arm_id, j, pb.VELOCITY_CONTROL, force=0.0)
            self._sim_time = 0.0
            self.truth = PyBulletTruth(self)
            self.contact_tally = ContactAccumulator()
            self._stop.clear()
        return self.actuate(home).pose

    def _index_joints(self, pb: Any, layout: ArmLayout) -> None:
        by_joint, by_link = {}, {}
        for j in range(pb.getNumJoints(self._arm_id)):
            info = pb.getJointInfo(self._arm_id, j)
            by_joint[info[1].decode()] = j
            by_link[info[12].decode()] = j
        self._layout = layout
        self._rigid_idx = [by_joint[n] for n in layout.rigid_joints]
        self._soft_idx = [by_joint[n] for n in layout.soft_joints]
        self._soft_axes = np.asarray(layout.soft_joint_axes, dtype=int)
        self._tip_idx = by_link[layout.tip_link]
        self._link_names = {v: k for k, v in by_link.items()} | {-1: "base"}
        self._soft_link_idx = {by_link[n] for n in layout.soft_links}
        self._tally_links = self._soft_link_idx | {self._tip_idx}
        self._self_pairs = SelfPairs.of_arm(pb, self._arm_id, self._soft_link_idx, self._link_names)
        self._all_idx = self._rigid_idx + self._soft_idx
        self._zeros = [0.0] * len(self._soft_idx)

    def close(self) -> None:
        with self._lock:
            if self._pb is not None:
                with contextlib.suppress(pybullet.error):
                    self._pb.disconnect()
            self._pb = None
            self._closed = True
            self._scene = None

    def __enter__(self) -> PyBulletArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stop(self) -> None:
        self._stop.set()

    # -- motion --------------------------------------------------------------------------
    def _control_step(self, pb: Any, m_xy: tuple[float, float]) -> float:
        """Apply the soft joints' spring, damping and chamber torques for one step; return the
        largest joint speed (rad/s) over the whole arm, read in the same call."""
        states = pb.getJointStates(self._arm_id, self._all_idx)
        qd_all = np.fromiter((s[1] for s in states), float, len(states))
        if self._soft_idx:
            sp = self.config.soft
            n_rigid = len(self._rigid_idx)
            q = np.fromiter((s[0] for s in states[n_rigid:]), float, len(self._soft_idx))
            qd = qd_all[n_rigid:]
            moment = np.where(self._soft_axes == 0, m_xy[0], m_xy[1])
            tau = moment - sp.stiffness * (q + sp.stiffening * q**3)
            # viscous damping, implicit: a zero-velocity motor bounded by damping * |qdot|
            pb.setJointMotorControlArray(
                self._arm_id,
                self._soft_idx,
                pb.VELOCITY_CONTROL,
                targetVelocities=self._zeros,
                forces=(sp.damping * np.abs(qd) + 1e-4).tolist(),
            )
            pb.setJointMotorControlArray(
                self._arm_id, self._soft_idx, pb.TORQUE_CONTROL, forces=tau.tolist()
            )
        return float(np.abs(qd_all).max())

    def _chamber_moment(self) -> tuple[float, float]:
        """Bending moment (N m) of the chambers about the links' x and y axes: the axial chamber
        forces F_i at offset r u_i give r F_i (u_i x z) = r F_i (sin a_i, -cos a_i, 0)."""
        sp = self.config.soft
        angles = np.deg2rad(np.asarray(self.arm.soft.chamber_angles_deg))
        force = self._pressures * KPA * sp.chamber_area
        return (
            sp.chamber_offset * float(force @ np.sin(angles)),
            -sp.chamber_offset * float(force @ np.cos(angles)),
        )

    def actuate(self, u: Array) -> ActuationReport:
        clip = clip_actuation(u, self._lower, self._upper)  # LimitError before anything moves
        with self._lock:
            pb = self._require_reset()
            cfg = self.config
            q_now = np.array([pb.getJointState(self._arm_id, j)[0] for j in self._rigid_idx])
            delta = clip.applied[:N_JOINTS] - q_now
            v_max = np.array([spec.max_velocity for spec in self.arm.rigid.joints])
            if cfg.joint_profile == "min-jerk":
                duration = move_duration(delta, v_max, cfg.joint_acceleration)
            else:
                duration = 0.0
                self._target(pb, clip.applied[:N_JOINTS], synchronised_speeds(delta, v_max))
            self._pressures = clip.applied[N_JOINTS:].copy()
            self._stop.clear()  # stop() halts the motion in progress, not a later one
            calm_needed = max(1, round(cfg.settle_time / cfg.time_step))
            budget = max(1, round(cfg.max_time / cfg.time_step))
            calm = steps = 0
            stopped = settled = False
            m_xy = self._chamber_moment()
            while steps < budget:
                if self._stop.is_set():
                    stopped = True
                    self._hold(pb)
                    break
                moving = steps * cfg.time_step < duration
                if moving:
                    self._setpoint(pb, q_now, delta, duration, (steps + 1) * cfg.time_step)
                speed = self._control_step(pb, m_xy)
                pb.stepSimulation()
                steps += 1
                self._sim_time += cfg.time_step
                calm = calm + 1 if speed < cfg.settle_velocity and not moving else 0
                if calm >= calm_needed:
                    settled = True
                    break
                if steps % SAMPLE_EVERY == 0:
                    self._sample_contacts(pb)
            self._sample_contacts(pb)
            self.contact_tally.end_motion()
            pose = self.read_pose()
        return ActuationReport(
            requested=np.asarray(u, dtype=float).copy(),
            applied=clip.applied,
            clipped=clip.clipped,
            pose=pose,
            settled=settled,
            steps=steps,
            sim_time=steps * cfg.time_step,
            stopped=stopped,
        )

    def _sample_contacts(self, pb: Any) -> None:
        """One sample of the truth contact tally: the scene contacts and the self-contacts."""
        self.contact_tally.sample(
            pb, self._arm_id, self._tally_links, self._bodies.names, self._link_names
        )
        self.contact_tally.sample_self(pb, self._arm_id, self._self_pairs)

    def _target(self, pb: Any, q: Array, speeds: Array) -> None:
        """Command the rigid joints to `q` (6,) rad, each at most at its speed in `speeds`."""
        for j, qj, spec, v in zip(self._rigid_idx, q, self.arm.rigid.joints, speeds, strict=True):
            pb.setJointMotorControl2(
                self._arm_id,
                j,
                pb.POSITION_CONTROL,
                targetPosition=float(qj),
                force=spec.max_effort,
                maxVelocity=float(v),
                positionGain=0.3,
                velocityGain=1.0,
            )

    def _setpoint(self, pb: Any, q0: Array, delta: Array, duration: float, t: float) -> None:
        """Command the rigid joints to where the minimum-jerk move from `q0` by `delta` (6,)
        rad over `duration` s is at time `t` s, with its velocity as the motors' target."""
        share, rate = (1.0, 0.0) if duration <= 0.0 else min_jerk(t / duration)
        speed = 0.0 if duration <= 0.0 else rate / duration
        for j, q, v, spec in zip(
            self._rigid_idx, q0 + share * delta, speed * delta, self.arm.rigid.joints, strict=True
        ):
            pb.setJointMotorControl2(
                self._arm_id,
                j,
                pb.POSITION_CONTROL,
                targetPosition=float(q),
                targetVelocity=float(v),
                force=spec.max_effort,
                maxVelocity=spec.max_velocity,
                positionGain=0.3,
                velocityGain=1.0,
            )

    def _hold(self, pb: Any) -> None:
        """Freeze the rigid joints where they are (the soft segment keeps its pressures)."""
        for j, spec in zip(self._rigid_idx, self.arm.rigid.joints, strict=True):
            q = pb.getJointState(self._arm_id, j)[0]
            pb.setJointMotorControl2(
                self._arm_id, j, pb.POSITION_CONTROL, targetPosition=q, force=spec.max_effort
            )

    # -- sensing -------------------------------------------------------------------------
    def true_tip(self) -> Array:
        """Noise-free T_world_tip (4, 4); simulator truth (used by `truth` and the sensor)."""
        pb = self._require_reset()
        st = pb.getLinkState(self._arm_id, self._tip_idx, computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(np.asarray(st[5]))
        T[:3, 3] = st[4]
        return T

    def read_pose(self) -> TipPose:
        with self._lock:
            T = self.true_tip()
            s = self.arm.sensor
            noisy = T.copy()
            noisy[:3, 3] += self._rng.normal(0.0, s.position_noise_m, 3)
            rot = self._rng.normal(0.0, np.radians(s.orientation_noise_deg), 3)
            noisy[:3, :3] = T[:3, :3] @ axis_angle_to_matrix(rot)
            return TipPose(T_world_tip=noisy, stamp=self._sim_time)

    def _averaged_pose(self, n: int) -> Array:
        """The mean of `n` tracker readings of the still tip (4, 4): positions averaged,
        rotations averaged and projected back onto SO(3)."""
        reads = [self.read_pose().T_world_tip for _ in range(n)]
        T = np.mean(reads, axis=0)
        U, _, Vt = np.linalg.svd(T[:3, :3])
        T[:3, :3] = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
        T[3] = (0.0, 0.0, 0.0, 1.0)
        return T

    def joint_state(self) -> JointState:
        with self._lock:
            pb = self._require_reset()
            states = pb.getJointStates(self._arm_id, self._rigid_idx)
            return JointState(
                positions=np.array([s[0] for s in states]),
                velocities=np.array([s[1] for s in states]),
                pressures=self._pressures.copy(),
            )

    def capture(self) -> CameraView:
        with self._lock:
            pb = self._require_reset()
            cam = self.arm.camera
            frame = render(
                pb, camera_from_tip(self.true_tip(), cam), cam, self._scene.scene.lighting
            )
            sensed = self._averaged_pose(self.config.capture_pose_samples)
            return CameraView(
                rgb=frame.rgb,
                T_world_cam=camera_from_tip(sensed, cam),
                K=cam.K,
                stamp=self._sim_time,
            )

    # -- for the truth object and viewers -------------------------------------------------
    @property
    def client(self) -> Any:
        """The PyBullet client (simulator side: truth, viewers, benchmarks)."""
        return self._require_reset()

    @property
    def scene_lighting(self) -> Any:
        """The current scene's `Lighting`."""
        self._require_reset()
        return self._scene.scene.lighting

    @property
    def scene_instance(self) -> Any:
        """The current `SceneInstance` (simulator side)."""
        self._require_reset()
        return self._scene
