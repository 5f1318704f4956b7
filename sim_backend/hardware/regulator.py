"""`SerialRegulator`: the chambers' pressure controller over a serial line (pyserial), speaking
`regulator_protocol`, with a heartbeat thread that keeps the controller's own watchdog fed."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from hyreach.arm_description import N_CHAMBERS
from hyreach.se3 import Array
from sim_backend.hardware.drivers import PressureState
from sim_backend.hardware.errors import (
    DeviceConnectionError,
    DeviceFaultError,
    DeviceFrameError,
    HardwareError,
)
from sim_backend.hardware.regulator_protocol import (
    decode_line,
    describe_flags,
    encode_line,
    format_pressures,
    parse_flags,
    parse_floats,
    parse_reading,
)
from sim_backend.hardware.settings import SerialRegulatorSettings


class SerialRegulator:
    """Host side of the pressure controller. Thread-safe: one request at a time."""

    def __init__(self, settings: SerialRegulatorSettings, pressure_max_kpa: float) -> None:
        self.settings = settings
        self.pressure_max = pressure_max_kpa
        self._port: Any = None
        self._io = threading.Lock()
        self._flags = 0
        self._last_heard = 0.0
        self._hb = 0
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None
        self.frame_errors = 0
        self.last_error: HardwareError | None = None

    # lifecycle ---------------------------------------------------------------------------

    def connect(self) -> None:
        """Open the port, identify the controller, arm its watchdog, clear latched flags and
        start the heartbeat."""
        if self._port is not None:
            return
        import serial  # lazily: only the hardware backend needs pyserial

        s = self.settings
        try:
            self._port = serial.serial_for_url(s.port, baudrate=s.baudrate, timeout=s.timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise DeviceConnectionError(
                f"cannot open the pressure controller on {s.port!r}: {exc}"
            ) from None
        ident = self._transact("ID").split()
        if len(ident) != 4 or ident[0] != "ID":
            self.close()
            raise DeviceFrameError(f"pressure controller on {s.port} answered ID with {ident!r}")
        device_max = parse_floats(ident[3:], 1, "ID pmax")[0]
        if device_max < self.pressure_max:
            self.close()
            raise HardwareError(
                f"pressure controller {ident[1]} allows only {device_max} kPa but the arm "
                f"description asks for up to {self.pressure_max} kPa; lower soft.pressure_max"
            )
        self._transact(f"TMO {round(s.device_timeout_s * 1000)}")
        self._transact("CLR")
        self._flags = 0
        self._closing.clear()
        self._thread = threading.Thread(target=self._heartbeat, name="regulator-hb", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the heartbeat (the controller then vents on its own) and close the port."""
        self._closing.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None
        with self._io:
            if self._port is not None:
                self._port.close()
                self._port = None

    # commands ----------------------------------------------------------------------------

    def set_pressures(self, p_kpa: Array) -> None:
        """Send setpoints (3,) kPa; they must already be within 0..pressure_max."""
        p = np.asarray(p_kpa, dtype=float)
        if p.shape != (N_CHAMBERS,) or (p < 0).any() or (p > self.pressure_max + 1e-9).any():
            raise HardwareError(f"refusing pressures {p.tolist()} kPa (0..{self.pressure_max})")
        text = format_pressures(p)
        reply = self._transact(f"SET {text}")
        if reply != f"OK SET {text}":
            raise DeviceFrameError(f"pressure controller acknowledged SET {text} as {reply!r}")

    def read(self) -> PressureState:
        """Measured and set pressures, from one GET."""
        r = parse_reading(self._transact("GET"))
        self._flags = r.flags
        return PressureState(np.array(r.measured), np.array(r.setpoint), time.monotonic())

    def hold(self) -> None:
        self._expect("HOLD")

    def vent(self) -> None:
        self._expect("VENT")

    def clear_faults(self) -> None:
        self._expect("CLR")
        self.read()

    def stop(self) -> None:
        """Hold the chambers where they are."""
        self.hold()

    # health ------------------------------------------------------------------------------

    def fault(self) -> str | None:
        if self._flags:
            return f"pressure controller fault: {describe_flags(self._flags)}"
        return None

    def last_heard(self) -> float:
        return self._last_heard

    # internals ---------------------------------------------------------------------------

    def _expect(self, cmd: str) -> None:
        reply = self._transact(cmd)
        if reply != f"OK {cmd}":
            raise DeviceFrameError(f"pressure controller answered {cmd} with {reply!r}")

    def _transact(self, request: str) -> str:
        """Send one request, return the reply body; ERR replies and bad lines raise."""
        with self._io:
            port = self._port
            if port is None:
                raise DeviceConnectionError("the pressure controller is not connected")
            try:
                port.reset_input_buffer()  # drop a late reply to an earlier, timed-out request
                port.write(encode_line(request))
                raw = port.readline()
            except OSError as exc:
                raise DeviceConnectionError(f"pressure controller I/O failed: {exc}") from None
        if not raw:
            raise DeviceConnectionError(
                f"pressure controller did not answer {request.split()[0]} within "
                f"{self.settings.timeout_s} s"
            )
        try:
            body = decode_line(raw)
        except DeviceFrameError as exc:
            self.frame_errors += 1
            self.last_error = exc
            raise
        if body.startswith("ERR"):
            parts = body.split(maxsplit=2)
            code = parts[1] if len(parts) > 1 else "?"
            exc_type = DeviceFaultError if code == "FAULT" else HardwareError
            raise exc_type(f"pressure controller refused {request!r}: {body}")
        self._last_heard = time.monotonic()
        return body

    def _heartbeat(self) -> None:
        while not self._closing.wait(self.settings.heartbeat_period_s):
            self._hb = (self._hb + 1) % 65536
            try:
                fields = self._transact(f"HB {self._hb}").split()
                if len(fields) != 3 or fields[:2] != ["HB", str(self._hb)]:
                    raise DeviceFrameError(f"heartbeat {self._hb} answered with {fields!r}")
                self._flags = parse_flags(fields[2], "heartbeat")
            except HardwareError as exc:  # stays stale: the watchdog decides
                self.last_error = exc
