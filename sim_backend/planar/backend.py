"""`PlanarBackend`: the hybrid arm in its vertical plane on pymunk, behind `ArmBackend`.

The three parallel joints (shoulder_lift, elbow, wrist_1) are simulated in the plane of the arm
and shoulder_pan, wrist_2 and wrist_3 are held fixed (their limits are [fixed, fixed], so any
other request is clipped and reported). The soft segment is a chain of spring-jointed links
under gravity that bends under the chambers' pressure moment and rests against obstacles cut
by the plane (see `sim_backend.planar.world`). Only the in-plane component of the chambers' net
bending moment acts: with the default wrist_3 that is chamber 1's axis, and any out-of-plane
bending the pressures ask for has no effect in this backend. It has no camera. Poses are
reported in 3D, in the world frame, on the plane (see `sim_backend.planar.geometry`).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from hyreach.actuation import clip_actuation, validate_actuation
from hyreach.arm_description import N_JOINTS
from hyreach.contacts import ContactReport
from hyreach.errors import BackendError, NotSupportedError
from hyreach.scene.schema import Scene
from hyreach.se3 import Array, axis_angle_to_matrix
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from sim_backend.planar.config import (
    PAN_INDEX,
    PLANAR_JOINTS,
    WRIST_2_INDEX,
    WRIST_3_INDEX,
    PlanarConfig,
)
from sim_backend.planar.geometry import PlanarGeometry, planar_geometry
from sim_backend.planar.scene_input import SceneGeometry, scene_geometry
from sim_backend.planar.sections import section
from sim_backend.planar.world import PlanarWorld

KIND = "planar"
CAPABILITIES = frozenset({"soft_segment", "simulator_truth"})
_J = list(PLANAR_JOINTS)
_YIELD_EVERY_S = 5e-4  # wall time between GIL releases in the stepping loop


class PlanarBackend:
    """The planar pymunk emulation of the hybrid arm. Also offers the evaluation-only
    `SimulatorTruth` methods (`true_tip_pose`, `contacts`, `goal_positions`)."""

    def __init__(self, config: PlanarConfig | None = None) -> None:
        self.config = config if config is not None else PlanarConfig()
        self.arm = self.config.arm
        c = self.config
        self.geometry: PlanarGeometry = planar_geometry(
            self.arm, c.shoulder_pan, c.wrist_2, c.wrist_3
        )
        self._lower = self.arm.actuation_lower.copy()
        self._upper = self.arm.actuation_upper.copy()
        for idx, value in (
            (PAN_INDEX, c.shoulder_pan),
            (WRIST_2_INDEX, c.wrist_2),
            (WRIST_3_INDEX, c.wrist_3),
        ):
            self._lower[idx] = self._upper[idx] = value
        self._vmax = np.array([self.arm.rigid.joints[i].max_velocity for i in PLANAR_JOINTS])
        self._world: PlanarWorld | None = None
        self._scene: SceneGeometry | None = None
        self._applied = np.zeros(len(self._lower))
        self._qdot = np.zeros(len(PLANAR_JOINTS))
        self._rng = np.random.default_rng(0)
        self._lock = threading.RLock()  # guards the world between steps
        self._busy = threading.Lock()  # one actuate / reset at a time
        self._stop = threading.Event()
        self._closed = False

    # description ------------------------------------------------------------------------

    def describe(self) -> BackendInfo:
        """What this backend is and can do; needs no reset."""
        c, g = self.config, self.geometry
        note = (
            f"UR5e in its vertical plane n.p = {g.offset:.4f} m (n = {np.round(g.n, 6).tolist()})"
            f" with shoulder_pan, wrist_2, wrist_3 fixed at {c.shoulder_pan:.4f}, "
            f"{c.wrist_2:.4f}, {c.wrist_3:.4f} rad; soft segment of {c.n_links} links bends "
            "in-plane only; no camera"
        )
        extra = {
            "plane_normal": ",".join(f"{v:.6f}" for v in g.n + 0.0),
            "plane_offset_m": f"{g.offset:.6f}",
            "fixed_joints": f"{c.shoulder_pan},{c.wrist_2},{c.wrist_3}",
            "time_step_s": f"{c.time_step}",
        }
        return BackendInfo(
            kind=KIND,
            capabilities=CAPABILITIES,
            lower=self._lower.copy(),
            upper=self._upper.copy(),
            note=note,
            extra=extra,
        )

    # lifecycle --------------------------------------------------------------------------

    def reset(self, scene: Scene | str | Path, seed: int = 0) -> TipPose:
        """Load `scene` randomised by `seed`, cut it with the plane, start the arm at the
        scene's home (clipped to the planar limits), let it settle there and return the sensed
        tip pose."""
        self._check_open()
        geo_scene = scene_geometry(scene, seed)
        home = clip_actuation(geo_scene.home, self._lower, self._upper).applied
        prims = (*geo_scene.obstacles, *geo_scene.goals.values())
        sections = [s for s in (section(p, self.geometry) for p in prims) if s is not None]
        with self._busy:
            with self._lock:
                self._world = PlanarWorld(
                    self.config, self.geometry, home[_J], sections, frozenset(geo_scene.goals)
                )
                self._scene = geo_scene
                noise_seed = self.config.sensor_seed
                self._rng = np.random.default_rng(seed if noise_seed is None else noise_seed)
                self._applied = home.copy()
                self._qdot = np.zeros(len(PLANAR_JOINTS))
            return self._actuate(home, home, np.zeros(len(home), bool)).pose

    def actuate(self, u: Array) -> ActuationReport:
        """Clip `u` (9,) (rad, kPa) to the planar limits, drive the rigid joints towards it at
        their maximum velocity (joint-space straight line) with the pressures applied, and
        step until every joint (rigid and soft) moves slower than `settle_velocity` for
        `settle_steps` steps, `max_steps` run out or `stop()` is called. A malformed `u` raises
        `LimitError` before anything moves."""
        requested = validate_actuation(u)
        clip = clip_actuation(requested, self._lower, self._upper)
        self._require_world()
        if not self._busy.acquire(blocking=False):
            raise BackendError("another actuate or reset is in progress on this PlanarBackend")
        try:
            return self._actuate(requested, clip.applied, clip.clipped)
        finally:
            self._busy.release()

    def _actuate(self, requested: Array, applied: Array, clipped: Array) -> ActuationReport:
        world = self._require_world()
        self._stop.clear()
        self._applied = applied.copy()
        pressures = applied[N_JOINTS:]
        torque = self.config.chamber_moment_gain * self.geometry.in_plane_bending(
            pressures @ self.arm.soft.chamber_dirs
        )
        target, dt, thr = applied[_J], world.dt, self.config.settle_velocity
        steps = calm = 0
        settled = stopped = False
        last_yield = time.perf_counter()
        while steps < self.config.max_steps:
            if self._stop.is_set():
                stopped = True
                break
            with self._lock:
                q = world.q3
                delta = target - q
                time_to_go = float(np.max(np.abs(delta) / self._vmax))
                q_next = target if time_to_go <= dt else q + delta * (dt / time_to_go)
                self._qdot = (q_next - q) / dt
                soft_speed = world.step(q_next, torque)
            steps += 1
            now = time.perf_counter()
            if now - last_yield > _YIELD_EVERY_S:  # let other threads (a stop() caller) run
                time.sleep(0)
                last_yield = time.perf_counter()
            calm = calm + 1 if max(soft_speed, float(np.max(np.abs(self._qdot)))) < thr else 0
            if calm >= self.config.settle_steps:
                settled = True
                break
        if stopped:
            self._qdot = np.zeros(len(PLANAR_JOINTS))
        return ActuationReport(
            requested=requested.copy(),
            applied=applied.copy(),
            clipped=np.asarray(clipped, bool),
            pose=self.read_pose(),
            settled=settled,
            steps=steps,
            sim_time=steps * dt,
            stopped=stopped,
        )

    def stop(self) -> None:
        """Make the running `actuate` return at its next step (thread-safe)."""
        self._stop.set()

    def close(self) -> None:
        """Release the physics world; idempotent."""
        self._stop.set()
        with self._lock:
            self._closed = True
            self._world = None
            self._scene = None

    def __enter__(self) -> PlanarBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # readings ---------------------------------------------------------------------------

    def read_pose(self) -> TipPose:
        """The tip pose sensor's reading: the true pose with isotropic Gaussian position noise
        (m) and a random rotation (rad) of `arm.sensor`'s sizes, seeded from the reset seed."""
        with self._lock:
            world = self._require_world()
            T = world.true_tip_pose()
            s = self.arm.sensor
            T[:3, 3] += self._rng.normal(0.0, s.position_noise_m, 3)
            rotvec = self._rng.normal(0.0, np.deg2rad(s.orientation_noise_deg), 3)
            T[:3, :3] = T[:3, :3] @ axis_angle_to_matrix(rotvec)
            return TipPose(T_world_tip=T, stamp=world.time)

    def capture(self) -> CameraView:
        """Not offered: raises `NotSupportedError`."""
        raise NotSupportedError("the planar backend has no camera; use the pybullet backend")

    def joint_state(self) -> JointState:
        """Joint angles (6,) rad (the fixed ones at their values), their velocities (6,) rad/s
        and the commanded pressures (3,) kPa."""
        with self._lock:
            world = self._require_world()
            pos = self._applied[:N_JOINTS].copy()
            pos[_J] = world.q3
            vel = np.zeros(N_JOINTS)
            vel[_J] = self._qdot
            return JointState(
                positions=pos, velocities=vel, pressures=self._applied[N_JOINTS:].copy()
            )

    # simulator truth (evaluation only) --------------------------------------------------

    def true_tip_pose(self) -> Array:
        """Noise-free T_world_tip (4, 4)."""
        with self._lock:
            return self._require_world().true_tip_pose()

    def contacts(self) -> ContactReport:
        """In-plane contacts between the arm and the scene's sections (and the ground)."""
        with self._lock:
            return self._require_world().contacts()

    def goal_positions(self) -> dict[str, Array]:
        """Centre (3,) m of every goal object of the current scene instance, by name."""
        with self._lock:
            self._require_world()
            assert self._scene is not None
            return {n: np.asarray(p.position, dtype=float) for n, p in self._scene.goals.items()}

    def soft_backbone(self) -> Array:
        """Truth: the simulated soft backbone (n_links + 1, 3) in world metres, base to tip."""
        with self._lock:
            return self.geometry.to_3d(self._require_world().soft_points())

    # helpers ----------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BackendError("this PlanarBackend is closed; create a new one")

    def _require_world(self) -> PlanarWorld:
        self._check_open()
        world = self._world
        if world is None:
            raise BackendError("PlanarBackend has no scene loaded; call reset(scene, seed) first")
        return world
