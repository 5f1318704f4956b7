"""One protocol per device of the rig. Each driver owns its connection and I/O thread,
timestamps what it receives with `time.monotonic()` (s), and reports a fault as a string
(None while healthy) so the adapter's watchdog can stop everything.

`stop()` halts what the device is doing and returns quickly; `close()` is idempotent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from hyreach.se3 import Array


@dataclass(frozen=True)
class RigidState:
    """Measured joints `q` (6,) rad and `qd` (6,) rad/s at host time `stamp` (s)."""

    q: Array
    qd: Array
    stamp: float


@dataclass(frozen=True)
class PressureState:
    """Measured chamber pressures (3,) kPa, the regulators' setpoints (3,) kPa, `stamp` (s)."""

    measured: Array
    setpoint: Array
    stamp: float


@dataclass(frozen=True)
class SensorPose:
    """The tracker's reading: `T_tracker_sensor` (4, 4) m of the sensor coil in the field
    generator's frame, received at host time `stamp` (s)."""

    T_tracker_sensor: Array
    stamp: float
    sequence: int


class Device(Protocol):
    """What every driver offers."""

    def connect(self) -> None: ...

    def stop(self) -> None: ...

    def fault(self) -> str | None: ...

    def close(self) -> None: ...


@runtime_checkable
class RigidArmDriver(Protocol):
    """A position-controlled 6-joint arm."""

    def connect(self) -> None: ...

    def state(self) -> RigidState:
        """The latest state; raises when none arrived yet."""
        ...

    def move_joints(self, q: Array, speed: float, accel: float) -> None:
        """Start a joint-space move to `q` (6,) rad at `speed` rad/s, `accel` rad/s^2."""
        ...

    def stop(self) -> None: ...

    def fault(self) -> str | None: ...

    def last_heard(self) -> float:
        """Host time (s) of the last state received."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class PressureDriver(Protocol):
    """The three chambers' pressure regulators."""

    def connect(self) -> None: ...

    def set_pressures(self, p_kpa: Array) -> None:
        """Set the setpoints (3,) kPa; returns once the controller acknowledged them."""
        ...

    def read(self) -> PressureState:
        """A fresh read-back (one request to the controller)."""
        ...

    def hold(self) -> None:
        """Freeze the setpoints at the measured pressures (stop)."""
        ...

    def vent(self) -> None:
        """Open every chamber to atmosphere (setpoints 0)."""
        ...

    def clear_faults(self) -> None:
        """Clear the controller's latched fault flags (after the cause was fixed)."""
        ...

    def stop(self) -> None: ...

    def fault(self) -> str | None: ...

    def last_heard(self) -> float:
        """Host time (s) of the last heartbeat (or any valid reply) acknowledged."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class PoseSensorDriver(Protocol):
    """The tip pose sensor."""

    def connect(self) -> None: ...

    def latest(self) -> SensorPose:
        """The last valid frame; raises the last frame error when the newest frame was bad."""
        ...

    def stop(self) -> None: ...

    def fault(self) -> str | None: ...

    def last_heard(self) -> float:
        """Host time (s) of the last valid frame."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class CameraDriver(Protocol):
    """The tip camera."""

    @property
    def K(self) -> Array:
        """Pinhole intrinsics (3, 3) px of the frames `read` returns."""
        ...

    def connect(self) -> None: ...

    def read(self) -> Array:
        """One RGB frame (H, W, 3) uint8, undistorted to the pinhole `K` (3, 3) px."""
        ...

    def stop(self) -> None: ...

    def fault(self) -> str | None: ...

    def close(self) -> None: ...
