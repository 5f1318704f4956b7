"""The electromagnetic tracker's binary frame (device and host side share this module).

The tracker streams one 46-byte little-endian frame per measurement:

| offset | size | field                                                             |
| ------ | ---- | ----------------------------------------------------------------- |
| 0      | 2    | sync `A5 5A`                                                      |
| 2      | 1    | version, 1                                                        |
| 3      | 1    | status: bit 0 pose valid (sensor in the field), bit 1 distortion  |
| 4      | 4    | uint32 sequence number                                            |
| 8      | 8    | uint64 device time, microseconds                                  |
| 16     | 12   | float32 x, y, z: sensor position in the field generator frame, m  |
| 28     | 16   | float32 qw, qx, qy, qz: sensor orientation, unit quaternion       |
| 44     | 2    | uint16 CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of bytes 2..43 |

A frame with a bad version, CRC or non-unit quaternion is rejected (`DeviceFrameError`) and the
parser resynchronises on the next sync word inside it (else skips the whole frame); other
bytes before a sync word are reported as junk.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from hyreach.se3 import Array, matrix_to_quat, quat_to_matrix
from sim_backend.hardware.errors import DeviceFrameError

SYNC = b"\xa5\x5a"
VERSION = 1
STATUS_VALID = 0x01
STATUS_DISTORTION = 0x02
_BODY = struct.Struct("<BBIQ3f4f")
FRAME_SIZE = len(SYNC) + _BODY.size + 2  # 46


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


@dataclass(frozen=True)
class TrackerFrame:
    """One decoded frame: `T_tracker_sensor` (4, 4) m, status bits, sequence, device time."""

    T_tracker_sensor: Array
    status: int
    sequence: int
    device_time_us: int

    @property
    def valid(self) -> bool:
        return bool(self.status & STATUS_VALID)


def encode_frame(T_tracker_sensor: Array, sequence: int, device_time_us: int,
                 status: int = STATUS_VALID) -> bytes:  # fmt: skip
    """The 46-byte frame for a sensor pose (4, 4)."""
    q = matrix_to_quat(np.asarray(T_tracker_sensor)[:3, :3])  # x, y, z, w
    p = np.asarray(T_tracker_sensor)[:3, 3]
    body = _BODY.pack(VERSION, status, sequence & 0xFFFFFFFF, device_time_us, *p,
                      q[3], q[0], q[1], q[2])  # fmt: skip
    return SYNC + body + struct.pack("<H", crc16_ccitt(body))


def decode_frame(frame: bytes) -> TrackerFrame:
    """Decode exactly one frame; raises `DeviceFrameError` naming what is wrong."""
    if len(frame) != FRAME_SIZE:
        raise DeviceFrameError(f"tracker frame must be {FRAME_SIZE} bytes, got {len(frame)}")
    if frame[:2] != SYNC:
        raise DeviceFrameError(f"tracker frame does not start with sync A5 5A: {frame[:2].hex()}")
    body = frame[2:-2]
    (crc,) = struct.unpack("<H", frame[-2:])
    if crc != crc16_ccitt(body):
        raise DeviceFrameError(
            f"tracker frame CRC mismatch (got {crc:04X}, computed {crc16_ccitt(body):04X})"
        )
    version, status, seq, t_us, x, y, z, qw, qx, qy, qz = _BODY.unpack(body)
    if version != VERSION:
        raise DeviceFrameError(f"tracker frame version {version}, this driver reads {VERSION}")
    q = np.array([qx, qy, qz, qw])
    values = np.array([x, y, z, *q])
    if not np.isfinite(values).all():
        raise DeviceFrameError("tracker frame holds non-finite numbers")
    norm = float(np.linalg.norm(q))
    if status & STATUS_VALID and abs(norm - 1.0) > 1e-3:
        raise DeviceFrameError(f"tracker frame quaternion is not unit (norm {norm:.4f})")
    T = np.eye(4)
    if status & STATUS_VALID:
        T[:3, :3] = quat_to_matrix(q)
        T[:3, 3] = (x, y, z)
    return TrackerFrame(T, status, seq, t_us)


class FrameParser:
    """Splits a byte stream into frames; each `feed` returns decoded frames and the errors of
    the rejected ones, in arrival order."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[TrackerFrame | DeviceFrameError]:
        self._buf += data
        out: list[TrackerFrame | DeviceFrameError] = []
        while True:
            start = self._buf.find(SYNC)
            if start < 0:
                keep = 1 if self._buf.endswith(SYNC[:1]) else 0
                if len(self._buf) > keep:
                    n = len(self._buf) - keep
                    out.append(DeviceFrameError(f"tracker sent {n} junk bytes without sync"))
                    del self._buf[:n]
                return out
            if start > 0:
                out.append(DeviceFrameError(f"tracker sent {start} junk bytes before a sync word"))
                del self._buf[:start]
            if len(self._buf) < FRAME_SIZE:
                return out
            try:
                out.append(decode_frame(bytes(self._buf[:FRAME_SIZE])))
                del self._buf[:FRAME_SIZE]
            except DeviceFrameError as exc:
                out.append(exc)
                # resynchronise on a sync word inside the rejected frame, else drop all of it
                nxt = self._buf.find(SYNC, 1, FRAME_SIZE)
                del self._buf[: nxt if nxt > 0 else FRAME_SIZE]
