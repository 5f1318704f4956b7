"""Settings of the hardware adapter: one pydantic model per driver, chosen by its `type` key,
and the whole rig's `HardwareConfig` loaded from a YAML or JSON file.

Pure pydantic: importing this module needs neither pyserial, OpenCV nor a vendor SDK.
Poses are given as a position `xyz` (m) and a unit quaternion `quat_xyzw`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.errors import ConfigError
from hyreach.se3 import Array, quat_to_matrix

Positive = Annotated[float, Field(gt=0)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class PoseSetting(_Frozen):
    """A rigid transform: translation `xyz` (m) and rotation `quat_xyzw` (normalised here)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @model_validator(mode="after")
    def _unit(self) -> PoseSetting:
        if not 0.5 < float(np.linalg.norm(self.quat_xyzw)) < 1.5:
            raise ValueError(
                f"quat_xyzw must be (close to) a unit quaternion, got {self.quat_xyzw}"
            )
        return self

    @property
    def matrix(self) -> Array:
        """The transform (4, 4)."""
        q = np.asarray(self.quat_xyzw, dtype=float)
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(q / np.linalg.norm(q))
        T[:3, 3] = self.xyz
        return T


class URRTDESettings(_Frozen):
    """A Universal Robots arm over RTDE (port 30004), driven through input registers read by the
    HyReach URScript program running on the controller (see docs/HARDWARE.md)."""

    type: Literal["ur-rtde"] = "ur-rtde"
    host: str = Field(description="controller IP address or host name")
    port: int = Field(30004, ge=1, le=65535)
    frequency_hz: float = Field(125.0, gt=0, le=500, description="state output rate")
    connect_timeout_s: Positive = 3.0


class URRTDELibSettings(_Frozen):
    """A Universal Robots arm through the `ur_rtde` library (`rtde_control`, `rtde_receive`),
    which uploads its own control script; needs `pip install ur_rtde`."""

    type: Literal["ur-rtde-lib"] = "ur-rtde-lib"
    host: str = Field(description="controller IP address or host name")
    frequency_hz: float = Field(125.0, gt=0, le=500)


RigidSettings = Annotated[URRTDESettings | URRTDELibSettings, Field(discriminator="type")]


class SerialRegulatorSettings(_Frozen):
    """Three pressure regulators behind one serial controller speaking the HyReach line
    protocol (`sim_backend.hardware.regulator_protocol`)."""

    type: Literal["serial-regulator"] = "serial-regulator"
    port: str = Field(description="device path (/dev/ttyUSB0) or pyserial URL")
    baudrate: int = Field(115200, gt=0)
    timeout_s: Positive = Field(0.25, description="reply timeout per request")
    heartbeat_period_s: Positive = 0.05
    device_timeout_s: Positive = Field(
        0.5, description="the controller vents on its own when no heartbeat came for this long"
    )


class SerialTrackerSettings(_Frozen):
    """An electromagnetic tracker streaming binary pose frames (`tracker_protocol`).
    `T_world_tracker` places the field generator in the world; `T_sensor_tip` is the
    sensor-to-tip calibration (the tip frame in the sensor coil's frame)."""

    type: Literal["serial-tracker"] = "serial-tracker"
    port: str = Field(description="device path or pyserial URL")
    baudrate: int = Field(115200, gt=0)
    T_world_tracker: PoseSetting = Field(default_factory=PoseSetting)
    T_sensor_tip: PoseSetting = Field(default_factory=PoseSetting)


class OpenCVCameraSettings(_Frozen):
    """A camera opened with `cv2.VideoCapture(source)`: a device index, a video file, a URL or
    an image-sequence pattern (`frames/img_%03d.png`). `calibration` is an OpenCV FileStorage
    file (YAML/JSON/XML) with `camera_matrix`, `distortion_coefficients`, `image_width`,
    `image_height`. `T_tip_cam` is the camera's pose (OpenCV axes) in the tip frame."""

    type: Literal["opencv"] = "opencv"
    source: int | str
    calibration: str
    undistort: bool = True
    loop: bool = Field(False, description="rewind a file source at its end (recordings)")
    T_tip_cam: PoseSetting = Field(default_factory=lambda: PoseSetting(xyz=(0.0, 0.0, 0.005)))


class NoCameraSettings(_Frozen):
    """No camera: `capture` raises `NotSupportedError`."""

    type: Literal["none"] = "none"


CameraSettings = Annotated[OpenCVCameraSettings | NoCameraSettings, Field(discriminator="type")]


class SafetySettings(_Frozen):
    """Limits and the watchdog, enforced in the adapter. Joint limits may only narrow the arm
    description's; `pressures_enabled: false` clips every pressure to 0 (dry run)."""

    joint_lower: tuple[float, ...] | None = Field(None, description="(6,) rad")
    joint_upper: tuple[float, ...] | None = Field(None, description="(6,) rad")
    pressure_max_kpa: float | None = Field(None, ge=0)
    pressures_enabled: bool = True
    joint_speed: Positive = Field(0.5, description="joint-space move speed, rad/s")
    joint_accel: Positive = Field(1.5, description="joint-space move acceleration, rad/s^2")
    max_joint_step: float | None = Field(
        None,
        gt=0,
        description="rad: targets farther than this from the measured joints are "
        "clipped towards them (and reported clipped)",
    )
    velocity_margin: float = Field(
        1.3, ge=1, description="measured speed above margin*limit: fault"
    )
    pose_timeout_s: Positive = Field(0.25, description="tracker frame age that trips the watchdog")
    state_timeout_s: Positive = Field(0.25, description="robot state age that trips it")
    heartbeat_timeout_s: Positive = Field(0.5, description="regulator heartbeat age that trips it")
    watchdog_period_s: Positive = 0.01
    settle_tolerance_rad: Positive = 0.003
    pressure_tolerance_kpa: Positive = 1.0
    settle_time_s: float = Field(0.04, ge=0)
    max_motion_time_s: Positive = 30.0

    @model_validator(mode="after")
    def _shapes(self) -> SafetySettings:
        for name in ("joint_lower", "joint_upper"):
            value = getattr(self, name)
            if value is not None and len(value) != N_JOINTS:
                raise ValueError(f"{name} must hold {N_JOINTS} angles (rad), got {len(value)}")
        return self


class HardwareConfig(_Frozen):
    """The hybrid rig: rigid arm, pressure regulators, tip tracker, tip camera, safety."""

    type: Literal["hardware"] = "hardware"
    arm: ArmDescription = Field(default_factory=ArmDescription)
    rigid: RigidSettings
    pressure: SerialRegulatorSettings
    tracker: SerialTrackerSettings
    camera: CameraSettings = Field(default_factory=NoCameraSettings)
    safety: SafetySettings = Field(default_factory=SafetySettings)
    control_period_s: float = Field(0.008, gt=0, le=0.1, description="actuate polling, s")

    @property
    def lower(self) -> Array:
        """Effective lower limits (9,): the arm's, narrowed by the safety settings."""
        lo = self.arm.actuation_lower.copy()
        if self.safety.joint_lower is not None:
            lo[:N_JOINTS] = np.maximum(lo[:N_JOINTS], self.safety.joint_lower)
        return lo

    @property
    def upper(self) -> Array:
        """Effective upper limits (9,); pressures 0 when `pressures_enabled` is false."""
        hi = self.arm.actuation_upper.copy()
        s = self.safety
        if s.joint_upper is not None:
            hi[:N_JOINTS] = np.minimum(hi[:N_JOINTS], s.joint_upper)
        p_max = self.arm.soft.pressure_max if s.pressure_max_kpa is None else s.pressure_max_kpa
        hi[N_JOINTS:] = min(p_max, self.arm.soft.pressure_max) if s.pressures_enabled else 0.0
        return np.maximum(hi, self.lower)

    @property
    def joint_speed(self) -> float:
        """The move speed sent (rad/s): the setting, capped by the slowest joint's limit."""
        return min(self.safety.joint_speed, *(j.max_velocity for j in self.arm.rigid.joints))


def _errors(exc: ValidationError) -> str:
    return "; ".join(
        f"{'.'.join(str(p) for p in e['loc']) or '<root>'}: {e['msg']}" for e in exc.errors()
    )


def parse_hardware_config(data: Any, base_dir: Path | None = None, source: str = "<config>"
                          ) -> HardwareConfig:  # fmt: skip
    """Validate a mapping; relative camera paths are taken relative to `base_dir`."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: a hardware config must be a mapping, got {type(data).__name__}"
        )
    data = dict(data)
    data.setdefault("type", "hardware")
    cam = data.get("camera")
    if base_dir is not None and isinstance(cam, dict) and cam.get("type") == "opencv":
        cam = dict(cam)
        for key in ("calibration", "source"):
            value = cam.get(key)
            if isinstance(value, str) and "://" not in value and not Path(value).is_absolute():
                cam[key] = str(base_dir / value)
        data["camera"] = cam
    try:
        return HardwareConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: invalid hardware config: {_errors(exc)}") from None


def load_hardware_config(path: str | Path) -> HardwareConfig:
    """Read a hardware config from a .yaml/.yml/.json file; errors name the file and field."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read hardware config: {exc}") from None
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f"{p}: not valid {p.suffix or 'YAML'}: {exc}") from None
    return parse_hardware_config(data, p.resolve().parent, str(p))
