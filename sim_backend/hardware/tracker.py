"""`SerialTracker`: the electromagnetic tip tracker streaming `tracker_protocol` frames over a
serial line, read by a background thread, with the sensor-to-tip calibration applied."""

from __future__ import annotations

import threading
import time
from typing import Any

from hyreach.se3 import Array
from sim_backend.hardware.drivers import SensorPose
from sim_backend.hardware.errors import DeviceConnectionError, DeviceFrameError, HardwareError
from sim_backend.hardware.settings import SerialTrackerSettings
from sim_backend.hardware.tracker_protocol import FrameParser


class SerialTracker:
    """Host side of the tracker. `tip_pose` turns a sensor reading into T_world_tip."""

    def __init__(self, settings: SerialTrackerSettings) -> None:
        self.settings = settings
        self.T_world_tracker = settings.T_world_tracker.matrix
        self.T_sensor_tip = settings.T_sensor_tip.matrix
        self._port: Any = None
        self._lock = threading.Lock()
        self._latest: SensorPose | None = None
        self._newest_error: HardwareError | None = None
        self._io_error: str | None = None
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.frame_errors = 0
        self.last_error: HardwareError | None = None

    def connect(self) -> None:
        """Open the port and start reading frames."""
        if self._port is not None:
            return
        import serial

        s = self.settings
        try:
            self._port = serial.serial_for_url(s.port, baudrate=s.baudrate, timeout=0.02)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise DeviceConnectionError(f"cannot open the tracker on {s.port!r}: {exc}") from None
        self._closing.clear()
        self._io_error = None
        self._thread = threading.Thread(target=self._read_loop, name="tracker-rx", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._closing.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._thread = None
        if self._port is not None:
            self._port.close()
            self._port = None

    def latest(self) -> SensorPose:
        """The last valid reading; the newest frame's error if it was rejected."""
        with self._lock:
            if self._newest_error is not None:
                raise self._newest_error
            if self._latest is None:
                raise HardwareError(f"no valid frame from the tracker on {self.settings.port} yet")
            return self._latest

    def tip_pose(self, reading: SensorPose) -> Array:
        """T_world_tip (4, 4) = T_world_tracker @ T_tracker_sensor @ T_sensor_tip."""
        return self.T_world_tracker @ reading.T_tracker_sensor @ self.T_sensor_tip

    def stop(self) -> None:
        """Nothing moves in a tracker; present so `stop()` reaches every device uniformly."""

    def fault(self) -> str | None:
        return self._io_error

    def last_heard(self) -> float:
        with self._lock:
            return 0.0 if self._latest is None else self._latest.stamp

    def _read_loop(self) -> None:
        parser = FrameParser()
        while not self._closing.is_set():
            try:
                data = self._port.read(4096) if self._port is not None else b""
            except (OSError, TypeError, AttributeError) as exc:
                if not self._closing.is_set():
                    self._io_error = f"tracker I/O failed: {exc}"
                return
            if not data:
                continue
            now = time.monotonic()
            for item in parser.feed(data):
                with self._lock:
                    if isinstance(item, DeviceFrameError):
                        self.frame_errors += 1
                        self.last_error = self._newest_error = item
                    elif not item.valid:
                        self._newest_error = HardwareError("tracker: sensor out of the field")
                    else:
                        self.frames += 1
                        self._newest_error = None
                        self._latest = SensorPose(item.T_tracker_sensor, now, item.sequence)
