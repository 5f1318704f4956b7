"""`URRTDEDriver` (type `ur-rtde`): a Universal Robots arm over the RTDE port, commanded
through the HyReach URScript program's input registers (`ur_program`).

Protective stops, emergency stops, a robot that is not running and a program that stopped
beating are surfaced by `fault()`, which the adapter's watchdog turns into a stop of everything.
"""

from __future__ import annotations

import contextlib
import threading
import time

import numpy as np

from hyreach.arm_description import N_JOINTS
from hyreach.se3 import Array
from sim_backend.hardware import rtde_wire as w
from sim_backend.hardware import ur_program as prog
from sim_backend.hardware.drivers import RigidState
from sim_backend.hardware.errors import (
    DeviceConnectionError,
    DeviceFaultError,
    HardwareError,
)
from sim_backend.hardware.rtde_client import RTDEClient
from sim_backend.hardware.settings import URRTDESettings

ACK_TIMEOUT_S = 1.0
HOST_HEARTBEAT_S = 0.05


class URRTDEDriver:
    """Host side of the HyReach register protocol on a UR controller."""

    def __init__(self, settings: URRTDESettings) -> None:
        self.settings = settings
        self._client = RTDEClient(settings.host, settings.port, settings.connect_timeout_s)
        self._cmd_lock = threading.Lock()
        self._seq = 0
        self._cmd = prog.CMD_NONE
        self._hb = 0
        self._hb_sent = 0.0
        self._target = np.zeros(N_JOINTS)
        self._speed, self._accel = 0.1, 0.5
        self._program_beat: int | None = None
        self._program_beat_time = 0.0
        self._connected = False

    # lifecycle ---------------------------------------------------------------------------

    def connect(self) -> None:
        """Connect, wait for the first state and check that the arm can be driven."""
        if self._connected:
            return
        s = self.settings
        self._client.connect(prog.OUTPUTS, prog.INPUTS, s.frequency_hz)
        t0 = time.monotonic()
        while not self._client.latest:
            if time.monotonic() - t0 > s.connect_timeout_s:
                self._client.close()
                raise DeviceConnectionError(f"no RTDE state from {s.host} after connecting")
            time.sleep(0.005)
        v = dict(self._client.latest)
        self._program_beat, self._program_beat_time = int(v[prog.OUT_PROGRAM_HB]), time.monotonic()  # type: ignore[arg-type]
        problem = self._problem(v, time.monotonic())
        if problem is not None:
            self._client.close()
            raise HardwareError(f"cannot drive the UR arm at {s.host}: {problem}")
        self._seq = int(v[prog.OUT_ACK])  # type: ignore[arg-type]
        self._target = np.asarray(v["actual_q"], dtype=float)
        self._client.on_data = self._on_data
        self._connected = True

    def close(self) -> None:
        if self._connected:
            with contextlib.suppress(HardwareError):
                self.stop()
        self._connected = False
        self._client.on_data = None
        self._client.close()

    # commands ----------------------------------------------------------------------------

    def move_joints(self, q: Array, speed: float, accel: float) -> None:
        """Start a joint move to `q` (6,) rad; returns once the program acknowledged it."""
        problem = self.fault()
        if problem is not None:
            raise DeviceFaultError(f"UR arm refuses to move: {problem}")
        with self._cmd_lock:
            self._target = np.asarray(q, dtype=float).copy()
            self._speed, self._accel = float(speed), float(accel)
            seq = self._next(prog.CMD_MOVEJ)
        self._wait_ack(seq)

    def stop(self) -> None:
        """Ask the program to `stopj`; does not wait (callable from any thread)."""
        if not self._connected:
            return
        with self._cmd_lock:
            self._next(prog.CMD_STOP)

    # readings ----------------------------------------------------------------------------

    def state(self) -> RigidState:
        c = self._client
        if c.newest_error is not None:
            raise c.newest_error
        with c._lock:
            v, stamp = c.latest, c.stamp
        if not v:
            raise DeviceConnectionError("no RTDE state received from the UR controller")
        return RigidState(
            np.asarray(v["actual_q"], dtype=float), np.asarray(v["actual_qd"], dtype=float), stamp
        )

    def fault(self) -> str | None:
        if self._client.io_error is not None:
            return self._client.io_error
        v = self._client.latest
        return self._problem(v, time.monotonic()) if v else None

    def last_heard(self) -> float:
        return self._client.stamp

    @property
    def messages(self) -> list[str]:
        """Text messages the controller sent (e.g. the program's)."""
        return list(self._client.messages)

    # internals ---------------------------------------------------------------------------

    def _problem(self, v: dict[str, w.Value], now: float) -> str | None:
        mode, safety = int(v["robot_mode"]), int(v["safety_mode"])  # type: ignore[arg-type]
        if safety not in (w.SAFETY_NORMAL, w.SAFETY_REDUCED):
            return f"safety mode is {w.SAFETY_NAMES.get(safety, safety)}; clear it on the pendant"
        if mode != w.ROBOT_MODE_RUNNING:
            return f"robot mode is {mode}, not running (7); power on and release the brakes"
        if int(v["runtime_state"]) != prog.RUNTIME_PLAYING:  # type: ignore[arg-type]
            return "the HyReach URScript program is not playing on the controller"
        if now - self._program_beat_time > prog.HOST_TIMEOUT_S:
            return f"the HyReach URScript program has not beaten for {prog.HOST_TIMEOUT_S} s"
        return None

    def _values(self) -> list[w.Value]:
        return [self._seq, self._cmd, self._hb, *map(float, self._target),
                self._speed, self._accel]  # fmt: skip

    def _next(self, cmd: int) -> int:
        self._seq = (self._seq + 1) % 2**31
        self._cmd = cmd
        self._client.send(self._values())
        return self._seq

    def _wait_ack(self, seq: int) -> None:
        t0 = time.monotonic()
        # acknowledged once the program's done sequence reached `seq` (a later stop counts)
        while (self._ack() - seq) % 2**31 >= 2**30:
            if self._client.io_error is not None:
                raise DeviceConnectionError(self._client.io_error)
            if time.monotonic() - t0 > ACK_TIMEOUT_S:
                raise HardwareError(
                    f"the UR program did not acknowledge command {seq} within {ACK_TIMEOUT_S} s"
                )
            time.sleep(0.002)

    def _ack(self) -> int:
        ack = self._client.latest.get(prog.OUT_ACK, -1)
        return ack if isinstance(ack, int) else -1

    def _on_data(self) -> None:
        now = time.monotonic()
        beat = self._client.latest.get(prog.OUT_PROGRAM_HB)
        if beat != self._program_beat:
            self._program_beat, self._program_beat_time = beat, now  # type: ignore[assignment]
        if now - self._hb_sent >= HOST_HEARTBEAT_S:
            self._hb_sent = now
            with self._cmd_lock:
                self._hb = (self._hb + 1) % 2**31
                with contextlib.suppress(DeviceConnectionError):  # surfaces as stale state
                    self._client.send(self._values())
