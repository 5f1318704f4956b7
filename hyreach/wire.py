"""The binary message format on zenoh: a JSON header (a pydantic model's fields) followed by
raw little-endian numpy arrays, so images, grids and paths travel as bytes, not JSON lists.

Frame: b"HYR1", a uint32 header length, the UTF-8 JSON header
{"type": str, "body": {...}, "arrays": [{"name", "dtype", "shape", "offset", "nbytes"}]},
then the array bytes. No pickle: only the dtypes below are accepted.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np
from pydantic import BaseModel

from hyreach.errors import HyReachError

MAGIC = b"HYR1"
DTYPES = {"float64", "float32", "uint8", "int32", "int64", "bool"}
MAX_HEADER = 16 * 1024 * 1024


class WireError(HyReachError):
    """A message could not be decoded; the text says what was wrong with it."""


def pack(
    kind: str, body: BaseModel | Mapping[str, Any], arrays: Mapping[str, np.ndarray] | None = None
) -> bytes:
    """Encode a message of type `kind` with a JSON body and named arrays."""
    meta, blobs, offset = [], [], 0
    for name, arr in (arrays or {}).items():
        a = np.asarray(arr)
        a = a if a.flags.c_contiguous else np.ascontiguousarray(a)  # (keeps 0-d arrays 0-d)
        dt = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if dt.name not in DTYPES:
            raise WireError(f"array {name!r} has unsupported dtype {a.dtype}")
        raw = a.astype(dt, copy=False).tobytes()
        meta.append(
            {
                "name": name,
                "dtype": dt.name,
                "shape": list(a.shape),
                "offset": offset,
                "nbytes": len(raw),
            }
        )
        blobs.append(raw)
        offset += len(raw)
    payload = body.model_dump(mode="json") if isinstance(body, BaseModel) else dict(body)
    header = json.dumps({"type": kind, "body": payload, "arrays": meta}).encode()
    return MAGIC + struct.pack("<I", len(header)) + header + b"".join(blobs)


def unpack(data: bytes) -> tuple[str, dict[str, Any], dict[str, np.ndarray]]:
    """Decode (type, body, arrays); raises `WireError` naming the problem."""
    if len(data) < 8 or data[:4] != MAGIC:
        raise WireError("not a HyReach message (bad magic)")
    (n,) = struct.unpack("<I", data[4:8])
    if n > MAX_HEADER or 8 + n > len(data):
        raise WireError(f"message header length {n} is invalid for a {len(data)}-byte message")
    try:
        header = json.loads(data[8 : 8 + n])
        kind, body, meta = header["type"], header["body"], header["arrays"]
    except (ValueError, KeyError, TypeError) as exc:
        raise WireError(f"message header is not valid: {exc}") from None
    base = 8 + n
    arrays: dict[str, np.ndarray] = {}
    for m in meta:
        try:
            name, dtype, shape, off, nb = (
                m["name"],
                m["dtype"],
                m["shape"],
                m["offset"],
                m["nbytes"],
            )
        except (KeyError, TypeError):
            raise WireError(f"array entry is malformed: {m!r}") from None
        if dtype not in DTYPES:
            raise WireError(f"array {name!r} has unsupported dtype {dtype!r}")
        if off < 0 or nb < 0 or base + off + nb > len(data):
            raise WireError(f"array {name!r} runs past the end of the message")
        count = int(np.prod(shape)) if shape else 1
        if count * np.dtype(dtype).itemsize != nb:
            raise WireError(f"array {name!r}: shape {shape} and {nb} bytes disagree")
        arrays[name] = (
            np.frombuffer(
                data, dtype=np.dtype(dtype).newbyteorder("<"), count=count, offset=base + off
            )
            .reshape(tuple(shape))
            .copy()
        )
    if not isinstance(body, dict):
        raise WireError("message body must be a JSON object")
    return str(kind), body, arrays
