"""`URRTDELibDriver` (type `ur-rtde-lib`): a Universal Robots arm through the `ur_rtde`
library (SDU Robotics), imported lazily. `rtde_control` uploads ur_rtde's own control script;
this driver has not been run against a controller in this project (see docs/HARDWARE.md)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from hyreach.se3 import Array
from sim_backend.hardware.drivers import RigidState
from sim_backend.hardware.errors import DeviceConnectionError, HardwareError
from sim_backend.hardware.rtde_wire import SAFETY_NAMES, SAFETY_NORMAL, SAFETY_REDUCED
from sim_backend.hardware.settings import URRTDELibSettings


class URRTDELibDriver:
    """Joint moves with `RTDEControlInterface.moveJ(asynchronous=True)`, state from
    `RTDEReceiveInterface`."""

    def __init__(self, settings: URRTDELibSettings) -> None:
        self.settings = settings
        self._ctl: Any = None
        self._rx: Any = None
        self._heard = 0.0

    def connect(self) -> None:
        if self._rx is not None:
            return
        try:
            import rtde_control
            import rtde_receive
        except ImportError as exc:
            raise HardwareError(
                f"rigid type 'ur-rtde-lib' needs `pip install ur_rtde`: {exc}"
            ) from None
        s = self.settings
        try:
            self._rx = rtde_receive.RTDEReceiveInterface(s.host, s.frequency_hz)
            self._ctl = rtde_control.RTDEControlInterface(s.host, s.frequency_hz)
        except RuntimeError as exc:
            raise DeviceConnectionError(f"ur_rtde cannot connect to {s.host}: {exc}") from None

    def state(self) -> RigidState:
        if self._rx is None:
            raise DeviceConnectionError("ur_rtde is not connected")
        q, qd = np.asarray(self._rx.getActualQ()), np.asarray(self._rx.getActualQd())
        if q.shape != (6,):
            raise DeviceConnectionError("ur_rtde returned no joint state")
        self._heard = time.monotonic()
        return RigidState(q, qd, self._heard)

    def move_joints(self, q: Array, speed: float, accel: float) -> None:
        if self._ctl is None:
            raise DeviceConnectionError("ur_rtde is not connected")
        if not self._ctl.moveJ([float(x) for x in q], float(speed), float(accel), True):
            raise HardwareError("ur_rtde refused the joint move (see the controller log)")

    def stop(self) -> None:
        if self._ctl is not None:
            self._ctl.stopJ(2.0, False)

    def fault(self) -> str | None:
        if self._rx is None:
            return None
        if not self._rx.isConnected():
            return "ur_rtde lost the RTDE connection"
        mode = int(self._rx.getSafetyMode())
        if mode not in (SAFETY_NORMAL, SAFETY_REDUCED):
            return f"safety mode is {SAFETY_NAMES.get(mode, mode)}; clear it on the pendant"
        return None

    def last_heard(self) -> float:
        if self._rx is not None and self._rx.isConnected():
            self._heard = time.monotonic()
        return self._heard

    def close(self) -> None:
        for iface in (self._ctl, self._rx):
            if iface is not None:
                try:
                    if iface is self._ctl:
                        iface.stopScript()
                    iface.disconnect()
                except RuntimeError:
                    pass
        self._ctl = self._rx = None
