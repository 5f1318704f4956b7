"""An emulated three-channel pressure controller speaking `regulator_protocol` on a pty.

It runs the controller's own watchdog (vents and latches WATCHDOG_VENTED when no valid
request came for the `TMO` time) and offers fault injection for tests: latched fault flags,
corrupted replies, and going silent."""

from __future__ import annotations

import threading
import time

import numpy as np

from sim_backend.hardware.emulators.plant import RigPlant
from sim_backend.hardware.emulators.pty_port import PtyPort
from sim_backend.hardware.errors import DeviceFrameError
from sim_backend.hardware.regulator_protocol import (
    FLAG_WATCHDOG_VENTED,
    decode_line,
    encode_line,
    format_pressures,
)

MODEL, FIRMWARE = "HYREACH-REG3", "1.0"


class RegulatorEmulator:
    """Serve the controller on `self.path` until `close()`."""

    def __init__(self, plant: RigPlant, pressure_max_kpa: float = 150.0) -> None:
        self.plant = plant
        self.pressure_max = pressure_max_kpa
        self.port = PtyPort()
        self.path = self.port.path
        self.flags = 0
        self.timeout_s = 1.0
        self.silent = False
        self.corrupt_replies = 0
        self.corrupt_only: str | None = None  # corrupt only replies to this request (e.g. GET)
        self.requests: list[str] = []
        self._last_valid = time.monotonic()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name="regulator-emu", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._closing.set()
        self._thread.join(timeout=2.0)
        self.port.close()

    # device behaviour --------------------------------------------------------------------

    def handle(self, body: str) -> str:
        """The reply body to one request body."""
        fields = body.split()
        if not fields:
            return "ERR SYNTAX empty request"
        cmd, args = fields[0], fields[1:]
        p = self.plant
        if cmd == "ID":
            return f"ID {MODEL} {FIRMWARE} {self.pressure_max:.2f}"
        if cmd == "SET":
            try:
                values = np.array([float(a) for a in args])
            except ValueError:
                return "ERR SYNTAX pressures must be numbers"
            if values.shape != (3,):
                return "ERR SYNTAX SET needs three pressures"
            if (values < 0).any() or (values > self.pressure_max).any():
                return f"ERR RANGE pressures must be 0..{self.pressure_max:.2f}"
            if self.flags & ~FLAG_WATCHDOG_VENTED:
                return "ERR FAULT clear the fault first"
            p.set_pressures(values)
            return f"OK SET {format_pressures(values)}"
        if cmd == "GET":
            _, _, meas, setp = p.snapshot()
            return f"P {format_pressures(meas)} {format_pressures(setp)} {self.flags:02X}"
        if cmd == "HB" and len(args) == 1 and args[0].isdigit():
            return f"HB {args[0]} {self.flags:02X}"
        if cmd == "HOLD":
            p.hold()
            return "OK HOLD"
        if cmd == "VENT":
            p.vent()
            return "OK VENT"
        if cmd == "TMO" and len(args) == 1 and args[0].isdigit():
            self.timeout_s = int(args[0]) / 1000
            return f"OK TMO {args[0]}"
        if cmd == "CLR":
            self.flags = 0
            return "OK CLR"
        return f"ERR SYNTAX unknown request {cmd}"

    def _reply(self, request: str, body: str) -> None:
        raw = encode_line(body)
        targeted = self.corrupt_only is None or (request.split() or ["?"])[0] == self.corrupt_only
        if self.corrupt_replies > 0 and targeted:
            self.corrupt_replies -= 1
            raw = raw[:-3] + (b"FF\n" if raw.endswith(b"*00\n") else b"00\n")  # bad checksum
        self.port.write(raw)

    def _run(self) -> None:
        buf = b""
        while not self._closing.is_set():
            data = self.port.read(0.01)
            now = time.monotonic()
            if now - self._last_valid > self.timeout_s and not self.flags & FLAG_WATCHDOG_VENTED:
                self.plant.vent()
                self.flags |= FLAG_WATCHDOG_VENTED
            buf += data
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                if self.silent:
                    continue
                try:
                    body = decode_line(line + b"\n")
                except DeviceFrameError:
                    self._reply("?", "ERR CHECKSUM bad request line")
                    continue
                self._last_valid = time.monotonic()
                self.requests.append(body)
                self._reply(body, self.handle(body))
