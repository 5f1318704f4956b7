"""Building the rig's drivers from a `HardwareConfig`, each chosen by its settings' `type`
(vendor SDKs, pyserial and OpenCV are imported only when a device is connected)."""

from __future__ import annotations

from dataclasses import dataclass

from sim_backend.hardware.drivers import (
    CameraDriver,
    Device,
    PoseSensorDriver,
    PressureDriver,
    RigidArmDriver,
)
from sim_backend.hardware.settings import (
    HardwareConfig,
    OpenCVCameraSettings,
    URRTDELibSettings,
)


@dataclass
class Drivers:
    """One driver per device; `camera` is None when the rig has none."""

    rigid: RigidArmDriver
    pressure: PressureDriver
    tracker: PoseSensorDriver
    camera: CameraDriver | None

    def all(self) -> list[Device]:
        """Every driver, in stop order (the arm first)."""
        out: list[Device] = [self.rigid, self.pressure, self.tracker]
        return out if self.camera is None else [*out, self.camera]

    def connect_order(self) -> list[Device]:
        """Every driver, feedback first: nothing moves before the tracker is listening."""
        out: list[Device] = [self.tracker, self.pressure, self.rigid]
        return out if self.camera is None else [*out, self.camera]


def make_drivers(config: HardwareConfig) -> Drivers:
    """The drivers `config` names (nothing is connected yet)."""
    from sim_backend.hardware.regulator import SerialRegulator
    from sim_backend.hardware.tracker import SerialTracker

    rigid: RigidArmDriver
    if isinstance(config.rigid, URRTDELibSettings):
        from sim_backend.hardware.ur_rtde_lib import URRTDELibDriver

        rigid = URRTDELibDriver(config.rigid)
    else:
        from sim_backend.hardware.ur_rtde import URRTDEDriver

        rigid = URRTDEDriver(config.rigid)
    camera: CameraDriver | None = None
    if isinstance(config.camera, OpenCVCameraSettings):
        from sim_backend.hardware.camera import OpenCVCamera

        cam = config.arm.camera
        camera = OpenCVCamera(config.camera, (cam.width, cam.height))
    return Drivers(
        rigid=rigid,
        pressure=SerialRegulator(config.pressure, config.arm.soft.pressure_max),
        tracker=SerialTracker(config.tracker),
        camera=camera,
    )
