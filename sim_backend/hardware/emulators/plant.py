"""The emulated rig's physics, shared by the device emulators so that the loop is consistent:
the UR emulator slews the joints, the regulator emulator slews the chamber pressures, and the
tracker emulator reports the tip pose hyreach's model (rigid DH FK + CC soft segment) gives
for the *measured* joints and pressures.

Joint moves are movej-like: every joint arrives at the same time, the farthest one at the
commanded speed (constant speed, no acceleration ramp). Pressures move towards their setpoints
at `pressure_rate` kPa/s (venting at twice that). State advances lazily, from the monotonic
clock, whenever an emulator reads it.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.se3 import Array, axis_angle_to_matrix, inverse


class RigPlant:
    """Joints `q` (6,) rad, their velocities (6,) rad/s, pressures `p` (3,) kPa."""

    def __init__(self, arm: ArmDescription, q0: Array, T_world_tracker: Array,
                 T_sensor_tip: Array, pressure_rate: float = 600.0,
                 position_noise_m: float = 0.0, orientation_noise_deg: float = 0.0,
                 seed: int = 0) -> None:  # fmt: skip
        self.arm = arm
        self.lock = threading.RLock()
        self.q = np.asarray(q0, dtype=float).copy()
        self.qd = np.zeros(N_JOINTS)
        self.q_target = self.q.copy()
        self.speed = 0.0
        self.p = np.zeros(3)
        self.p_set = np.zeros(3)
        self.venting = False
        self.pressure_rate = pressure_rate
        self.T_world_tracker = np.asarray(T_world_tracker, dtype=float)
        self.T_sensor_tip = np.asarray(T_sensor_tip, dtype=float)
        self.noise = (position_noise_m, np.deg2rad(orientation_noise_deg))
        self._rng = np.random.default_rng(seed)
        self._t = time.monotonic()
        self.moves: list[Array] = []  # every joint target commanded, for tests
        self.stops = 0

    def advance(self) -> None:
        """Integrate from the last call to now."""
        with self.lock:
            now = time.monotonic()
            dt, self._t = now - self._t, now
            if dt <= 0:
                return
            delta = self.q_target - self.q
            far = float(np.max(np.abs(delta)))
            if far < 1e-12 or self.speed <= 0:
                self.qd = np.zeros(N_JOINTS)
            else:
                step = min(1.0, self.speed * dt / far)
                q_new = self.q_target.copy() if step >= 1.0 else self.q + delta * step
                self.qd = (q_new - self.q) / dt
                self.q = q_new
            rate = self.pressure_rate * (2.0 if self.venting else 1.0) * dt
            self.p = self.p + np.clip(self.p_set - self.p, -rate, rate)

    # commands ----------------------------------------------------------------------------

    def move(self, q: Array, speed: float) -> None:
        with self.lock:
            self.advance()
            self.q_target = np.asarray(q, dtype=float).copy()
            self.speed = float(speed)
            self.moves.append(self.q_target.copy())

    def stop_joints(self) -> None:
        with self.lock:
            self.advance()
            self.q_target = self.q.copy()
            self.qd = np.zeros(N_JOINTS)
            self.stops += 1

    def set_pressures(self, p: Array) -> None:
        with self.lock:
            self.advance()
            self.p_set = np.asarray(p, dtype=float).copy()
            self.venting = False

    def hold(self) -> None:
        with self.lock:
            self.advance()
            self.p_set = self.p.copy()

    def vent(self) -> None:
        with self.lock:
            self.advance()
            self.p_set = np.zeros(3)
            self.venting = True

    # readings ----------------------------------------------------------------------------

    def snapshot(self) -> tuple[Array, Array, Array, Array]:
        """(q, qd, p, p_set) now."""
        with self.lock:
            self.advance()
            return self.q.copy(), self.qd.copy(), self.p.copy(), self.p_set.copy()

    def true_tip_pose(self) -> Array:
        """T_world_tip (4, 4) of the model at the measured joints and pressures."""
        q, _, p, _ = self.snapshot()
        return tip_pose(np.concatenate([q, p]), self.arm)[0]

    def sensor_pose(self) -> Array:
        """T_tracker_sensor (4, 4) as the tracker measures it, with its noise."""
        T_tracker_sensor = (
            inverse(self.T_world_tracker) @ self.true_tip_pose() @ inverse(self.T_sensor_tip)
        )
        sp, so = self.noise
        if sp > 0 or so > 0:
            with self.lock:
                T_tracker_sensor[:3, 3] += self._rng.normal(0.0, sp, 3)
                rot = axis_angle_to_matrix(self._rng.normal(0.0, so, 3))
            T_tracker_sensor[:3, :3] = T_tracker_sensor[:3, :3] @ rot
        return T_tracker_sensor
