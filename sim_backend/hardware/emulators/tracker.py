"""An emulated electromagnetic tracker streaming `tracker_protocol` frames on a pty at
`rate_hz`, measuring the plant's tip through the inverse of the sensor-to-tip calibration.
Fault injection: `silent` (no frames), `corrupt` (next n frames get a bad CRC), `junk(data)`,
`out_of_field`."""

from __future__ import annotations

import threading
import time

from sim_backend.hardware.emulators.plant import RigPlant
from sim_backend.hardware.emulators.pty_port import PtyPort
from sim_backend.hardware.tracker_protocol import STATUS_VALID, encode_frame


class TrackerEmulator:
    def __init__(self, plant: RigPlant, rate_hz: float = 200.0) -> None:
        self.plant = plant
        self.period = 1.0 / rate_hz
        self.port = PtyPort()
        self.path = self.port.path
        self.silent = False
        self.out_of_field = False
        self.corrupt = 0
        self.sent = 0
        self._seq = 0
        self._t0 = time.monotonic()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name="tracker-emu", daemon=True)
        self._thread.start()

    def junk(self, data: bytes) -> None:
        """Write raw bytes into the stream (line noise)."""
        self.port.write(data)

    def close(self) -> None:
        self._closing.set()
        self._thread.join(timeout=2.0)
        self.port.close()

    def _run(self) -> None:
        while not self._closing.wait(self.period):
            self.port.read(0)  # discard anything the host sends
            if self.silent:
                continue
            self._seq += 1
            status = 0 if self.out_of_field else STATUS_VALID
            t_us = int((time.monotonic() - self._t0) * 1e6)
            frame = encode_frame(self.plant.sensor_pose(), self._seq, t_us, status)
            if self.corrupt > 0:
                self.corrupt -= 1
                frame = frame[:20] + bytes([frame[20] ^ 0xFF]) + frame[21:]
            self.port.write(frame)
            self.sent += 1
