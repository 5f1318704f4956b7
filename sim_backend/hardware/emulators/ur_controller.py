"""An emulated UR controller: an RTDE (protocol 2) server on a loopback TCP port, with the
HyReach URScript program's register semantics (`ur_program`) built in, moving the plant.

It answers the protocol-version, controller-version, setup, start and pause requests, streams
the negotiated outputs at the requested rate and applies input packages. Fault injection:
`protective_stop()`, `corrupt_next` (a data package of the wrong length), `silent` (stop
streaming), `program_running`."""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time

from sim_backend.hardware import rtde_wire as w
from sim_backend.hardware import ur_program as prog
from sim_backend.hardware.emulators.plant import RigPlant
from sim_backend.hardware.errors import HardwareError

CONTROLLER_VERSION = (5, 11, 0, 0)
_OUTPUT_TYPES = {
    "timestamp": "DOUBLE",
    "actual_q": "VECTOR6D",
    "actual_qd": "VECTOR6D",
    "target_q": "VECTOR6D",
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "runtime_state": "UINT32",
    "speed_scaling": "DOUBLE",
    **{f"output_int_register_{i}": "INT32" for i in range(48)},
    **{f"output_double_register_{i}": "DOUBLE" for i in range(48)},
}
_INPUT_TYPES = {
    **{f"input_int_register_{i}": "INT32" for i in range(48)},
    **{f"input_double_register_{i}": "DOUBLE" for i in range(48)},
}


class URControllerEmulator:
    """Listens on 127.0.0.1:`port` (0: any free port, see `self.port`)."""

    def __init__(self, plant: RigPlant, port: int = 0, host: str = "127.0.0.1") -> None:
        self.plant = plant
        self.safety_mode = w.SAFETY_NORMAL
        self.robot_mode = w.ROBOT_MODE_RUNNING
        self.program_running = True
        self.silent = False
        self.corrupt_next = 0
        self.registers: dict[str, float | int] = {"output_int_register_0": 0}
        self.commands: list[tuple[int, int]] = []  # (seq, cmd) executed
        self._done_seq = 0
        self._host_hb: int | None = None
        self._host_hb_time = time.monotonic()
        self._beat = 0
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._server = socket.create_server((host, port))
        self._server.settimeout(0.1)
        self.host, self.port = host, self._server.getsockname()[1]
        self._threads: list[threading.Thread] = []
        self._accept = threading.Thread(target=self._accept_loop, name="ur-emu", daemon=True)
        self._accept.start()

    def protective_stop(self) -> None:
        """As the controller does on a collision: stop the joints, safety mode 3."""
        self.plant.stop_joints()
        self.safety_mode = 3

    def close(self) -> None:
        self._closing.set()
        self._server.close()
        self._accept.join(timeout=2.0)
        for t in self._threads:
            t.join(timeout=2.0)

    # server ------------------------------------------------------------------------------

    def _accept_loop(self) -> None:
        while not self._closing.is_set():
            try:
                conn, _ = self._server.accept()
            except (TimeoutError, OSError):
                continue
            t = threading.Thread(target=self._serve, args=(conn,), daemon=True)
            self._threads.append(t)
            t.start()

    def _serve(self, conn: socket.socket) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        send_lock = threading.Lock()
        out: w.Recipe | None = None
        inp: w.Recipe | None = None
        freq = 125.0
        streaming = threading.Event()
        streamer: threading.Thread | None = None

        def send(ptype: int, payload: bytes = b"") -> None:
            with send_lock:
                conn.sendall(w.pack(ptype, payload))

        try:
            while not self._closing.is_set():
                ptype, body = w.recv_package(conn)
                if ptype == w.REQUEST_PROTOCOL_VERSION:
                    ok = len(body) == 2 and struct.unpack(">H", body)[0] in (1, 2)
                    send(ptype, struct.pack(">B", int(ok)))
                elif ptype == w.GET_URCONTROL_VERSION:
                    send(ptype, struct.pack(">IIII", *CONTROLLER_VERSION))
                elif ptype == w.SETUP_OUTPUTS:
                    freq = struct.unpack(">d", body[:8])[0]
                    names = [n for n in body[8:].decode().split(",") if n]  # ur_rtde ends with ","
                    types = [_OUTPUT_TYPES.get(n, w.NOT_FOUND) for n in names]
                    out = w.Recipe(1, tuple(names), tuple(types))
                    send(ptype, struct.pack(">B", 1) + ",".join(types).encode())
                elif ptype == w.SETUP_INPUTS:
                    names = [n for n in body.decode().split(",") if n]
                    types = [_INPUT_TYPES.get(n, w.NOT_FOUND) for n in names]
                    inp = w.Recipe(2, tuple(names), tuple(types))
                    send(ptype, struct.pack(">B", 2) + ",".join(types).encode())
                elif ptype == w.START:
                    ok = out is not None and w.NOT_FOUND not in out.types
                    send(ptype, struct.pack(">B", int(ok)))
                    if ok and streamer is None:
                        streaming.set()
                        args = (out, freq, send, streaming)
                        streamer = threading.Thread(target=self._stream, args=args, daemon=True)
                        streamer.start()
                elif ptype == w.PAUSE:
                    streaming.clear()
                    send(ptype, struct.pack(">B", 1))
                elif (ptype == w.DATA_PACKAGE and inp is not None and body[:1] == b"\x02"
                      and w.NOT_FOUND not in inp.types):  # fmt: skip
                    self._apply_inputs(inp.unpack_values(body))
        except (OSError, HardwareError):
            pass
        finally:
            streaming.clear()
            self._closing_conn(conn)
            if streamer is not None:
                streamer.join(timeout=2.0)

    @staticmethod
    def _closing_conn(conn: socket.socket) -> None:
        with contextlib.suppress(OSError):
            conn.close()

    def _stream(self, recipe: w.Recipe, freq: float, send: object, on: threading.Event) -> None:
        period = 1.0 / max(1.0, min(freq, 500.0))
        next_t = time.monotonic()
        while on.is_set() and not self._closing.is_set():
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
            self._program_step()
            if self.silent:
                continue
            payload = recipe.pack_values([self._value(n) for n in recipe.names])
            if self.corrupt_next > 0:
                self.corrupt_next -= 1
                payload = payload[:-3]
            try:
                send(w.DATA_PACKAGE, payload)  # type: ignore[operator]
            except OSError:
                return

    # the HyReach program's semantics -----------------------------------------------------

    def _apply_inputs(self, values: dict[str, w.Value]) -> None:
        with self._lock:
            self.registers.update(values)  # type: ignore[arg-type]
            if not self.program_running:
                return
            seq = int(values.get(prog.IN_SEQ, self._done_seq))  # type: ignore[arg-type]
            hb = values.get(prog.IN_HOST_HB)
            if hb != self._host_hb:
                self._host_hb, self._host_hb_time = hb, time.monotonic()  # type: ignore[assignment]
            if seq == self._done_seq:
                return
            cmd = int(values.get(prog.IN_CMD, prog.CMD_NONE))  # type: ignore[arg-type]
            if cmd == prog.CMD_MOVEJ and self.safety_mode == w.SAFETY_NORMAL:
                q = [float(values[n]) for n in prog.IN_Q]  # type: ignore[arg-type]
                self.plant.move(q, float(values[prog.IN_SPEED]))  # type: ignore[arg-type]
            else:
                self.plant.stop_joints()
            self._done_seq = seq
            self.registers[prog.OUT_ACK] = seq
            self.commands.append((seq, cmd))

    def _program_step(self) -> None:
        with self._lock:
            if not self.program_running:
                return
            self._beat += 1
            self.registers[prog.OUT_PROGRAM_HB] = self._beat
            moving = bool((abs(self.plant.q_target - self.plant.q) > 1e-9).any())
            if moving and time.monotonic() - self._host_hb_time > prog.HOST_TIMEOUT_S:
                self.plant.stop_joints()

    def _value(self, name: str) -> w.Value:
        q, qd, _, _ = self.plant.snapshot() if name in ("actual_q", "actual_qd") else (
            None, None, None, None)  # fmt: skip
        if name == "timestamp":
            return time.monotonic() - self._t0
        if name == "actual_q":
            return tuple(map(float, q))  # type: ignore[arg-type]
        if name == "actual_qd":
            return tuple(map(float, qd))  # type: ignore[arg-type]
        if name == "target_q":
            return tuple(map(float, self.plant.q_target))
        if name == "robot_mode":
            return self.robot_mode
        if name == "safety_mode":
            return self.safety_mode
        if name == "runtime_state":
            return prog.RUNTIME_PLAYING if self.program_running else 1
        if name == "speed_scaling":
            return 1.0
        kind = _OUTPUT_TYPES[name]
        return self.registers.get(name, 0 if kind == "INT32" else 0.0)
