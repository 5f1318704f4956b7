"""Errors raised by the hardware adapter and its drivers, all `BackendError`s."""

from __future__ import annotations

from hyreach.errors import BackendError


class HardwareError(BackendError):
    """A device of the rig failed, could not be reached or was used out of its lifecycle."""


class DeviceConnectionError(HardwareError):
    """A device could not be opened or stopped answering (port, host, cable, power)."""


class DeviceFrameError(HardwareError):
    """A device sent a malformed frame (bad sync, length, checksum or syntax); it is rejected
    and nothing is commanded on the strength of it."""


class DeviceFaultError(HardwareError):
    """A device reported a fault (protective stop, regulator fault, sensor out of field), or the
    watchdog tripped; every device has been stopped and the chambers vented."""


class StaleFeedbackError(DeviceFaultError):
    """Pose feedback, robot state or a heartbeat is older than the watchdog allows."""
