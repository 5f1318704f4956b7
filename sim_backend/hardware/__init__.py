"""The hardware adapter: `HardwareArm` behind `ArmBackend`, composed of one driver per device
(UR arm over RTDE, pressure regulators and EM tracker over serial, OpenCV camera), each chosen
by a `type` key in `HardwareConfig`; safety limits and a watchdog in the adapter; protocol-level
device emulators in `sim_backend.hardware.emulators`.

Importing this package loads neither pyserial, OpenCV nor a vendor SDK.
"""

from sim_backend.hardware.arm import HardwareArm
from sim_backend.hardware.errors import (
    DeviceConnectionError,
    DeviceFaultError,
    DeviceFrameError,
    HardwareError,
    StaleFeedbackError,
)
from sim_backend.hardware.settings import (
    HardwareConfig,
    load_hardware_config,
    parse_hardware_config,
)

__all__ = [
    "DeviceConnectionError",
    "DeviceFaultError",
    "DeviceFrameError",
    "HardwareArm",
    "HardwareConfig",
    "HardwareError",
    "StaleFeedbackError",
    "load_hardware_config",
    "parse_hardware_config",
]
