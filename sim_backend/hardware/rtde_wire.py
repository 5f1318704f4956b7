"""The Universal Robots RTDE wire protocol (version 2), written from UR's published RTDE guide;
shared by the host client (`rtde_client`) and the controller emulator.

Every package is a big-endian header `uint16 size` (whole package, header included) and
`uint8 type`, then a payload. Values of a recipe are packed back to back, big-endian.
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from sim_backend.hardware.errors import DeviceConnectionError, DeviceFrameError

PROTOCOL_VERSION = 2
REQUEST_PROTOCOL_VERSION = 86  # 'V'
GET_URCONTROL_VERSION = 118  # 'v'
TEXT_MESSAGE = 77  # 'M'
DATA_PACKAGE = 85  # 'U'
SETUP_OUTPUTS = 79  # 'O'
SETUP_INPUTS = 73  # 'I'
START = 83  # 'S'
PAUSE = 80  # 'P'
KNOWN_TYPES = frozenset(
    {REQUEST_PROTOCOL_VERSION, GET_URCONTROL_VERSION, TEXT_MESSAGE, DATA_PACKAGE,
     SETUP_OUTPUTS, SETUP_INPUTS, START, PAUSE}
)  # fmt: skip
HEADER = struct.Struct(">HB")
MAX_PACKAGE = 4096

# RTDE variable types and their big-endian struct codes
TYPE_CODES = {
    "BOOL": "?",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "DOUBLE": "d",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}
NOT_FOUND = "NOT_FOUND"
IN_USE = "IN_USE"

# robot_mode and safety_mode values (UR's RTDE guide)
ROBOT_MODE_RUNNING = 7
SAFETY_NORMAL = 1
SAFETY_REDUCED = 2
SAFETY_NAMES = {
    1: "normal",
    2: "reduced",
    3: "protective stop",
    4: "recovery",
    5: "safeguard stop",
    6: "system emergency stop",
    7: "robot emergency stop",
    8: "violation",
    9: "fault",
}

Value = float | int | bool | tuple[float, ...] | tuple[int, ...]


def pack(ptype: int, payload: bytes = b"") -> bytes:
    """One package."""
    return HEADER.pack(HEADER.size + len(payload), ptype) + payload


def recv_exact(sock: socket.socket, n: int) -> bytes:
    """Exactly `n` bytes, or `DeviceConnectionError` when the peer closes."""
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise DeviceConnectionError("RTDE connection closed by the peer")
        buf += chunk
    return bytes(buf)


def recv_package(sock: socket.socket) -> tuple[int, bytes]:
    """(type, payload) of the next package; malformed headers raise `DeviceFrameError`."""
    size, ptype = HEADER.unpack(recv_exact(sock, HEADER.size))
    if size < HEADER.size or size > MAX_PACKAGE:
        raise DeviceFrameError(f"RTDE package size {size} is out of range")
    if ptype not in KNOWN_TYPES:
        raise DeviceFrameError(f"RTDE package type {ptype} is unknown")
    return ptype, recv_exact(sock, size - HEADER.size)


@dataclass(frozen=True)
class Recipe:
    """A negotiated list of variables with their RTDE types and recipe id."""

    recipe_id: int
    names: tuple[str, ...]
    types: tuple[str, ...]

    @property
    def fmt(self) -> str:
        return ">" + "".join(TYPE_CODES[t] for t in self.types)

    def pack_values(self, values: Sequence[Value]) -> bytes:
        """A DATA_PACKAGE payload: recipe id then the values in recipe order."""
        flat: list[float | int | bool] = []
        for v in values:
            flat.extend(v if isinstance(v, tuple | list) else [v])
        return struct.pack(">B", self.recipe_id) + struct.pack(self.fmt, *flat)

    def unpack_values(self, payload: bytes) -> dict[str, Value]:
        """Decode a DATA_PACKAGE payload of this recipe by variable name."""
        if not payload or payload[0] != self.recipe_id:
            got = payload[0] if payload else None
            raise DeviceFrameError(f"RTDE data for recipe {got}, expected {self.recipe_id}")
        size = struct.calcsize(self.fmt)
        if len(payload) - 1 != size:
            raise DeviceFrameError(
                f"RTDE data package holds {len(payload) - 1} bytes, recipe needs {size}"
            )
        flat = list(struct.unpack(self.fmt, payload[1:]))
        out: dict[str, Value] = {}
        for name, t in zip(self.names, self.types, strict=True):
            n = int(TYPE_CODES[t][0]) if TYPE_CODES[t][0].isdigit() else 1
            out[name] = tuple(flat[:n]) if n > 1 else flat[0]
            del flat[:n]
        return out


def encode_text(text: str, source: str = "hyreach", level: int = 1) -> bytes:
    """A TEXT_MESSAGE payload (protocol 2: length-prefixed message and source, level)."""
    m, s = text.encode()[:255], source.encode()[:255]
    return struct.pack(">B", len(m)) + m + struct.pack(">B", len(s)) + s + struct.pack(">B", level)


def decode_text(payload: bytes) -> str:
    """The message of a TEXT_MESSAGE payload (best effort for odd lengths)."""
    if not payload:
        return ""
    n = payload[0]
    return payload[1 : 1 + n].decode(errors="replace")
