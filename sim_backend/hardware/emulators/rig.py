"""`EmulatedRig`: the plant and every device emulator started together, and the
`HardwareConfig` (or config file) that points a `HardwareArm` at them."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hyreach.arm_description import N_JOINTS, ArmDescription
from sim_backend.hardware.emulators.camera import write_camera_files
from sim_backend.hardware.emulators.plant import RigPlant
from sim_backend.hardware.emulators.regulator import RegulatorEmulator
from sim_backend.hardware.emulators.tracker import TrackerEmulator
from sim_backend.hardware.emulators.ur_controller import URControllerEmulator
from sim_backend.hardware.settings import HardwareConfig, PoseSetting, parse_hardware_config

# the field generator beside the table, and a sensor coil 12 mm behind the tip, turned 90 deg
T_WORLD_TRACKER = PoseSetting(xyz=(0.6, -0.4, 0.0), quat_xyzw=(0.0, 0.0, 0.3826834, 0.9238795))
T_SENSOR_TIP = PoseSetting(xyz=(0.0, 0.0, 0.012), quat_xyzw=(0.0, 0.0, 0.7071068, 0.7071068))
HOME_Q = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0)


class EmulatedRig:
    """Start with `with EmulatedRig() as rig:`; `rig.config()` is a matching config."""

    def __init__(self, arm: ArmDescription | None = None, workdir: Path | None = None,
                 tracker_rate_hz: float = 200.0, camera: bool = True) -> None:  # fmt: skip
        self.arm = arm if arm is not None else ArmDescription()
        self._tmp = None if workdir is not None else tempfile.TemporaryDirectory(prefix="hyrig-")
        self.workdir = workdir if workdir is not None else Path(self._tmp.name)  # type: ignore[union-attr]
        self.plant = RigPlant(
            self.arm, np.array(HOME_Q), T_WORLD_TRACKER.matrix, T_SENSOR_TIP.matrix
        )
        self.ur = URControllerEmulator(self.plant)
        self.regulator = RegulatorEmulator(
            self.plant, pressure_max_kpa=1.5 * self.arm.soft.pressure_max
        )
        self.tracker = TrackerEmulator(self.plant, rate_hz=tracker_rate_hz)
        self.camera_source: str | None = None
        self.calibration: Path | None = None
        if camera:
            self.camera_source, self.calibration = write_camera_files(
                self.workdir / "camera", self.arm.camera
            )

    def config_data(self, **safety: Any) -> dict[str, Any]:
        """A plain config mapping (what a config file holds); `safety` overrides settings."""
        data: dict[str, Any] = {
            "type": "hardware",
            "arm": self.arm.model_dump(mode="json"),
            "rigid": {"type": "ur-rtde", "host": self.ur.host, "port": self.ur.port},
            "pressure": {"type": "serial-regulator", "port": self.regulator.path},
            "tracker": {
                "type": "serial-tracker",
                "port": self.tracker.path,
                "T_world_tracker": T_WORLD_TRACKER.model_dump(mode="json"),
                "T_sensor_tip": T_SENSOR_TIP.model_dump(mode="json"),
            },
            # fast moves; staleness limits with headroom for a loaded test machine
            "safety": {
                "joint_speed": 3.0,
                "joint_accel": 10.0,
                "pose_timeout_s": 0.5,
                "state_timeout_s": 0.5,
                "heartbeat_timeout_s": 1.0,
                **safety,
            },
        }
        if self.camera_source is not None:
            data["camera"] = {
                "type": "opencv",
                "source": self.camera_source,
                "calibration": str(self.calibration),
                "loop": True,
            }
        return data

    def config(self, **safety: Any) -> HardwareConfig:
        return parse_hardware_config(self.config_data(**safety))

    def write_config(self, path: Path, **safety: Any) -> Path:
        path.write_text(yaml.safe_dump(self.config_data(**safety), sort_keys=False))
        return path

    def joints(self) -> np.ndarray:
        """The plant's joints (6,) rad now."""
        return self.plant.snapshot()[0][:N_JOINTS]

    def close(self) -> None:
        for emu in (self.tracker, self.regulator, self.ur):
            emu.close()
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> EmulatedRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
