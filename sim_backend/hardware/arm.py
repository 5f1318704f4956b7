"""`HardwareArm`: the hybrid rig (UR arm, pressure regulators, EM tip tracker, tip camera)
behind `ArmBackend`, with the safety layer between callers and devices.

Safety: every command is validated and clipped to the effective limits (and a per-command
joint step, when set) before anything is sent; the regulators get their setpoints before the
arm moves; a watchdog thread stops the arm and vents the chambers when the robot state, the
tracker's frames or the regulator heartbeat go stale, a driver reports a fault, or a joint
moves faster than allowed. A tripped watchdog latches: `actuate` raises `DeviceFaultError`
until `reset` finds every device healthy again.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hyreach.actuation import validate_actuation
from hyreach.arm_description import N_JOINTS
from hyreach.errors import BackendError, NotSupportedError
from hyreach.scene.schema import Scene
from hyreach.se3 import Array
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from sim_backend.hardware.drivers import Device
from sim_backend.hardware.errors import DeviceFaultError, HardwareError, StaleFeedbackError
from sim_backend.hardware.rig import Drivers, make_drivers
from sim_backend.hardware.safety import Feed, Watchdog, limit_command, velocity_problem
from sim_backend.hardware.settings import HardwareConfig, OpenCVCameraSettings

KIND = "hardware"
_FRESH_WAIT_S = 3.0  # after connecting, every feed must have spoken within this
_HEALTHY_WAIT_S = 1.0  # a reset after a trip waits this long for the rig to recover


class HardwareArm:
    """The real hybrid arm. Devices are connected by the first `reset`; `describe` needs none."""

    def __init__(self, config: HardwareConfig, drivers: Drivers | None = None) -> None:
        self.config = config
        self.arm = config.arm
        self._lower, self._upper = config.lower, config.upper
        self.drivers = drivers if drivers is not None else make_drivers(config)
        cam = config.camera
        self._T_tip_cam = cam.T_tip_cam.matrix if isinstance(cam, OpenCVCameraSettings) else None
        self._commanded = np.zeros(len(self._lower))
        self._stop = threading.Event()
        self._busy = threading.Lock()
        self._stop_lock = threading.Lock()
        self._command_gen = 0
        self._stopped_gen = -1
        self.watchdog: Watchdog | None = None
        self.stop_log: list[tuple[float, str]] = []  # (monotonic s, what) of stops and trips
        self._ready = False
        self._closed = False

    # description ------------------------------------------------------------------------

    def describe(self) -> BackendInfo:
        c = self.config
        caps = {"soft_segment"} | ({"capture"} if self.drivers.camera is not None else set())
        extra = {
            "rigid": f"{c.rigid.type} {c.rigid.host}",
            "pressure": f"{c.pressure.type} {c.pressure.port}",
            "tracker": f"{c.tracker.type} {c.tracker.port}",
            "camera": c.camera.type
            + (f" {c.camera.source}" if isinstance(c.camera, OpenCVCameraSettings) else ""),
            "joint_speed_rad_s": f"{c.joint_speed}",
            "pressures_enabled": str(c.safety.pressures_enabled).lower(),
        }
        return BackendInfo(
            kind=KIND,
            capabilities=frozenset(caps),
            lower=self._lower.copy(),
            upper=self._upper.copy(),
            note="the physical hybrid rig; scenes only give the home actuation, seeds are ignored",
            extra=extra,
        )

    # lifecycle --------------------------------------------------------------------------

    def connect(self) -> None:
        """Connect every device and start the watchdog (done by the first `reset`)."""
        self._check_open()
        if self.watchdog is not None:
            return
        done: list[Device] = []
        try:
            for d in self.drivers.connect_order():
                d.connect()
                done.append(d)
        except Exception:
            for d in reversed(done):
                d.close()
            raise
        s, dr = self.config.safety, self.drivers
        feeds = [
            Feed("robot state", dr.rigid.last_heard, s.state_timeout_s, dr.rigid.fault),
            Feed(
                "regulator heartbeat",
                dr.pressure.last_heard,
                s.heartbeat_timeout_s,
                dr.pressure.fault,
            ),
            Feed("tracker pose", dr.tracker.last_heard, s.pose_timeout_s, dr.tracker.fault),
        ]
        self.watchdog = Watchdog(feeds, s.watchdog_period_s, self._on_trip, self._velocity)
        self.watchdog.start()
        self._wait_fresh()
        self.watchdog.armed = True

    def reset(self, scene: Scene | str | Path, seed: int = 0) -> TipPose:
        """Resolve `scene` (only its home actuation is used: the real world is what it is),
        connect on first use, clear a latched trip if every device is healthy, move home."""
        self._check_open()
        from sim_backend.scenes import load_scene

        home = np.asarray(load_scene(scene).home, dtype=float)  # SceneError before anything
        self.connect()
        assert self.watchdog is not None
        if self.watchdog.reason is not None:
            problem = self._wait_healthy(_HEALTHY_WAIT_S)
            if problem is not None:
                raise DeviceFaultError(f"cannot reset, the rig is still unhealthy: {problem}")
            self.drivers.pressure.clear_faults()
            self.watchdog.clear()
        if not self._busy.acquire(blocking=False):
            raise BackendError("another actuate or reset is in progress on this HardwareArm")
        try:
            self._ready = True
            return self._move(home).pose
        finally:
            self._busy.release()

    def actuate(self, u: Array) -> ActuationReport:
        """Validate and clip `u` (9,) (rad, kPa), set the pressures, start the joint move and
        poll every `control_period_s` until the joints and pressures settle, `stop()` is
        called or `max_motion_time_s` passes. Raises `LimitError` for a malformed `u` and
        `DeviceFrameError` for a malformed device frame, both before anything is sent, and
        `DeviceFaultError` when the watchdog trips."""
        requested = validate_actuation(u)
        self._require_ready()
        if not self._busy.acquire(blocking=False):
            raise BackendError("another actuate or reset is in progress on this HardwareArm")
        try:
            return self._move(requested)
        finally:
            self._busy.release()

    def stop(self) -> None:
        """Halt the arm and hold the chambers (thread-safe); reaches every device once per
        command, however often it is called."""
        self._stop.set()
        with self._stop_lock:
            if self._stopped_gen == self._command_gen or self.watchdog is None:
                return
            self._stopped_gen = self._command_gen
            self.stop_log.append((time.monotonic(), "stop"))
            self._each_driver("stop")

    def close(self) -> None:
        """Stop the arm, vent the chambers, close every device; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self.watchdog is not None:
            self.watchdog.close()
            self._each_driver("stop")
            self._safe(self.drivers.pressure.vent)
        for d in self.drivers.all():
            self._safe(d.close)
        self._ready = False

    def __enter__(self) -> HardwareArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # readings ---------------------------------------------------------------------------

    def read_pose(self) -> TipPose:
        """T_world_tip from the tracker's newest valid frame and the sensor-to-tip calibration;
        `StaleFeedbackError` when that frame is older than `pose_timeout_s`."""
        self._require_ready()
        tracker = self.drivers.tracker
        reading = tracker.latest()
        age = time.monotonic() - reading.stamp
        if age > self.config.safety.pose_timeout_s:
            raise StaleFeedbackError(f"the newest tracker frame is {age:.3f} s old")
        return TipPose(T_world_tip=tracker.tip_pose(reading), stamp=reading.stamp)  # type: ignore[attr-defined]

    def capture(self) -> CameraView:
        """One undistorted RGB frame with T_world_cam from the sensed tip pose."""
        camera = self.drivers.camera
        if camera is None or self._T_tip_cam is None:
            raise NotSupportedError("this hardware rig has no camera configured (camera.type)")
        self._require_ready()
        rgb = camera.read()
        pose = self.read_pose()
        T_world_cam = pose.T_world_tip @ self._T_tip_cam
        return CameraView(rgb=rgb, T_world_cam=T_world_cam, K=camera.K.copy(), stamp=pose.stamp)

    def joint_state(self) -> JointState:
        """Measured joints (6,) rad and velocities (6,) rad/s; commanded pressures (3,) kPa."""
        self._require_ready()
        st = self.drivers.rigid.state()
        return JointState(st.q.copy(), st.qd.copy(), self._commanded[N_JOINTS:].copy())

    # internals --------------------------------------------------------------------------

    def _move(self, requested: Array) -> ActuationReport:
        dr, s = self.drivers, self.config.safety
        self._stop.clear()
        self._raise_if_tripped()
        # preflight: every device must have sent a well-formed, fresh frame (no motion yet)
        q_now = dr.rigid.state().q
        dr.tracker.latest()
        dr.pressure.read()
        clip = limit_command(requested, self._lower, self._upper, q_now, s.max_joint_step)
        applied = clip.applied
        target, p_target = applied[:N_JOINTS], applied[N_JOINTS:]
        t0 = time.monotonic()
        with self._stop_lock:
            self._command_gen += 1
        try:
            dr.pressure.set_pressures(p_target)
            self._commanded = applied.copy()
            if not self._stop.is_set():
                dr.rigid.move_joints(target, self.config.joint_speed, s.joint_accel)
            steps, settled, calm_since = 0, False, None
            while not self._stop.wait(self.config.control_period_s):
                self._raise_if_tripped()
                steps += 1
                st, pr = dr.rigid.state(), dr.pressure.read()
                now = time.monotonic()
                near = (
                    float(np.max(np.abs(st.q - target))) < s.settle_tolerance_rad
                    and float(np.max(np.abs(st.qd))) < 10 * s.settle_tolerance_rad
                    and float(np.max(np.abs(pr.measured - p_target))) < s.pressure_tolerance_kpa
                )
                calm_since = (calm_since or now) if near else None
                if calm_since is not None and now - calm_since >= s.settle_time_s:
                    settled = True
                    break
                if now - t0 > s.max_motion_time_s:
                    break
        except HardwareError as exc:
            if self.watchdog is not None and not isinstance(exc, DeviceFaultError):
                self.watchdog.trip(f"{type(exc).__name__} during a motion: {exc}")
            raise
        stopped = self._stop.is_set() and not settled
        self._raise_if_tripped()
        return ActuationReport(
            requested=requested.copy(),
            applied=applied.copy(),
            clipped=clip.clipped.copy(),
            pose=self.read_pose(),
            settled=settled,
            steps=max(steps, 1),
            sim_time=time.monotonic() - t0,
            stopped=stopped,
        )

    def _on_trip(self, reason: str) -> None:
        """Watchdog trip: stop the arm, vent the chambers (a running `actuate` sees the
        latched reason at its next control step)."""
        self.stop_log.append((time.monotonic(), f"trip: {reason}"))
        self._safe(self.drivers.rigid.stop)
        self._safe(self.drivers.pressure.vent)
        for d in self.drivers.all()[2:]:
            self._safe(d.stop)
        self._commanded[N_JOINTS:] = 0.0

    def _velocity(self) -> str | None:
        if not self._ready:
            return None
        try:
            qd = self.drivers.rigid.state().qd
        except HardwareError:
            return None  # judged by the state feed's staleness and fault
        return velocity_problem(qd, self.config.joint_speed, self.config.safety.velocity_margin)

    def _raise_if_tripped(self) -> None:
        if self.watchdog is not None and self.watchdog.reason is not None:
            raise DeviceFaultError(
                f"the hardware watchdog stopped the rig: {self.watchdog.reason}; fix the cause "
                "and call reset(scene) to resume"
            )

    def _wait_fresh(self) -> None:
        assert self.watchdog is not None
        t0 = time.monotonic()
        while True:
            stale = [f.name for f in self.watchdog.feeds if f.last_heard() < t0 - 1e-3]
            if not stale:
                return
            if time.monotonic() - t0 > _FRESH_WAIT_S:
                self.close()
                raise StaleFeedbackError(f"no data from {', '.join(stale)} after connecting")
            time.sleep(0.005)

    def _wait_healthy(self, timeout_s: float) -> str | None:
        """None once the watchdog finds no problem, else the last problem after `timeout_s`."""
        assert self.watchdog is not None
        t0 = time.monotonic()
        while (problem := self.watchdog.check()) is not None:
            if time.monotonic() - t0 > timeout_s:
                return problem
            time.sleep(0.01)
        return None

    def _each_driver(self, method: str) -> None:
        for d in self.drivers.all():
            self._safe(getattr(d, method))

    def _safe(self, fn: Callable[[], object]) -> None:
        try:
            fn()
        except Exception as exc:  # a stop must reach the other devices whatever this one does
            self.stop_log.append((time.monotonic(), f"{fn}: {exc}"))

    def _check_open(self) -> None:
        if self._closed:
            raise BackendError("this HardwareArm is closed; create a new one")

    def _require_ready(self) -> None:
        self._check_open()
        if not self._ready:
            raise BackendError("HardwareArm is not connected; call reset(scene, seed) first")
