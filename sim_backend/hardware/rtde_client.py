"""A small RTDE (protocol 2) client: negotiate, set up an output and an input recipe, stream
the outputs on a background thread and send input packages."""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
from collections.abc import Callable, Sequence

from sim_backend.hardware import rtde_wire as w
from sim_backend.hardware.errors import DeviceConnectionError, DeviceFrameError, HardwareError


class RTDEClient:
    """One RTDE connection. `latest` holds the newest output values by name, `stamp` their
    host arrival time (s, monotonic)."""

    def __init__(self, host: str, port: int = 30004, timeout_s: float = 3.0) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self._sock: socket.socket | None = None
        self._write = threading.Lock()
        self._lock = threading.Lock()
        self._out: w.Recipe | None = None
        self._in: w.Recipe | None = None
        self._thread: threading.Thread | None = None
        self._closing = threading.Event()
        self.latest: dict[str, w.Value] = {}
        self.stamp = 0.0
        self.newest_error: DeviceFrameError | None = None
        self.io_error: str | None = None
        self.frame_errors = 0
        self.messages: list[str] = []
        self.controller_version: tuple[int, int, int, int] = (0, 0, 0, 0)
        self.on_data: Callable[[], None] | None = None

    def connect(self, outputs: Sequence[str], inputs: Sequence[str], frequency_hz: float) -> None:
        """Connect and negotiate; raises `DeviceConnectionError` or `HardwareError`."""
        try:
            self._sock = socket.create_connection((self.host, self.port), self.timeout_s)
        except OSError as exc:
            raise DeviceConnectionError(
                f"cannot reach the UR controller's RTDE port {self.host}:{self.port}: {exc}"
            ) from None
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        ok = self._request(w.REQUEST_PROTOCOL_VERSION, struct.pack(">H", w.PROTOCOL_VERSION))
        if ok[:1] != b"\x01":
            raise HardwareError(f"the controller refused RTDE protocol {w.PROTOCOL_VERSION}")
        ver = self._request(w.GET_URCONTROL_VERSION)
        if len(ver) != 16:
            raise DeviceFrameError(f"RTDE controller version reply has {len(ver)} bytes, not 16")
        self.controller_version = struct.unpack(">IIII", ver)
        out = self._request(
            w.SETUP_OUTPUTS, struct.pack(">d", frequency_hz) + ",".join(outputs).encode()
        )
        self._out = self._recipe(out, outputs, "output")
        inp = self._request(w.SETUP_INPUTS, ",".join(inputs).encode())
        self._in = self._recipe(inp, inputs, "input")
        if self._request(w.START)[:1] != b"\x01":
            raise HardwareError("the controller refused to start the RTDE stream")
        self._sock.settimeout(None)
        self._closing.clear()
        self._thread = threading.Thread(target=self._read_loop, name="rtde-rx", daemon=True)
        self._thread.start()

    def send(self, values: Sequence[w.Value]) -> None:
        """One input package with every input variable, in recipe order."""
        if self._sock is None or self._in is None:
            raise DeviceConnectionError("RTDE is not connected")
        data = w.pack(w.DATA_PACKAGE, self._in.pack_values(values))
        try:
            with self._write:
                self._sock.sendall(data)
        except OSError as exc:
            raise DeviceConnectionError(f"RTDE send failed: {exc}") from None

    def close(self) -> None:
        self._closing.set()
        sock, self._sock = self._sock, None
        if sock is not None:
            with contextlib.suppress(OSError), self._write:
                sock.sendall(w.pack(w.PAUSE))
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
            sock.close()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None

    # internals ---------------------------------------------------------------------------

    def _request(self, ptype: int, payload: bytes = b"") -> bytes:
        assert self._sock is not None
        try:
            self._sock.sendall(w.pack(ptype, payload))
            while True:
                rtype, body = w.recv_package(self._sock)
                if rtype == w.TEXT_MESSAGE:
                    self.messages.append(w.decode_text(body))
                elif rtype == ptype:
                    return body
        except TimeoutError:
            raise DeviceConnectionError(
                f"the UR controller did not answer RTDE request {chr(ptype)!r} within "
                f"{self.timeout_s} s"
            ) from None

    def _recipe(self, reply: bytes, names: Sequence[str], kind: str) -> w.Recipe:
        if not reply:
            raise DeviceFrameError(f"empty RTDE {kind} setup reply")
        types = tuple(reply[1:].decode(errors="replace").split(","))
        bad = [n for n, t in zip(names, types, strict=False) if t in (w.NOT_FOUND, w.IN_USE)]
        if len(types) != len(names) or bad:
            raise HardwareError(
                f"RTDE {kind} setup failed for {bad or list(names)} (types {list(types)}); an "
                "input IN_USE is taken by another RTDE client or a fieldbus"
            )
        unknown = [t for t in types if t not in w.TYPE_CODES]
        if unknown:
            raise DeviceFrameError(f"RTDE {kind} setup returned unknown types {unknown}")
        return w.Recipe(reply[0], tuple(names), types)

    def _read_loop(self) -> None:
        assert self._out is not None
        while not self._closing.is_set():
            sock = self._sock
            if sock is None:
                return
            try:
                ptype, body = w.recv_package(sock)
            except DeviceFrameError as exc:  # the byte stream lost its framing: unrecoverable
                self.frame_errors += 1
                self.newest_error = exc
                self.io_error = f"RTDE stream corrupted: {exc}"
                return
            except (OSError, DeviceConnectionError) as exc:
                if not self._closing.is_set():
                    self.io_error = f"RTDE connection lost: {exc}"
                return
            if ptype == w.TEXT_MESSAGE:
                self.messages.append(w.decode_text(body))
                continue
            if ptype != w.DATA_PACKAGE:
                continue
            try:
                values = self._out.unpack_values(body)
            except DeviceFrameError as exc:
                self.frame_errors += 1
                self.newest_error = exc
                continue
            with self._lock:
                self.latest, self.stamp, self.newest_error = values, time.monotonic(), None
            if self.on_data is not None:
                self.on_data()
