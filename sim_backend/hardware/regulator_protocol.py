"""The pressure controller's serial line protocol (host and device side share this module).

Every line, both ways, is ASCII `BODY*CS\\n`: CS is the XOR of BODY's bytes as two upper-case
hex digits (as in NMEA 0183). Pressures are kPa gauge with two decimals; chambers are listed
1, 2, 3. The host sends one request and waits for its one reply:

| request            | reply                              | meaning                              |
| ------------------ | ---------------------------------- | ------------------------------------ |
| `ID`               | `ID <model> <firmware> <pmax>`     | identify; pmax in kPa                |
| `SET p1 p2 p3`     | `OK SET p1 p2 p3`                  | new setpoints (echoed as accepted)   |
| `GET`              | `P m1 m2 m3 s1 s2 s3 FF`           | measured, setpoints, fault flags hex |
| `HB n`             | `HB n FF`                          | heartbeat n (0..65535), fault flags  |
| `HOLD`             | `OK HOLD`                          | setpoints := measured                |
| `VENT`             | `OK VENT`                          | setpoints 0, exhaust valves open     |
| `TMO ms`           | `OK TMO ms`                        | device-side watchdog timeout         |
| `CLR`              | `OK CLR`                           | clear latched fault flags            |

Any request can instead be answered `ERR <CODE> <text>` (CODE: CHECKSUM, SYNTAX, RANGE, FAULT).
The controller vents by itself (and latches flag WATCHDOG_VENTED) when no valid request came
for the `TMO` time: a host that dies leaves the chambers empty.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim_backend.hardware.errors import DeviceFrameError

FLAG_OVERPRESSURE = 0x01
FLAG_SUPPLY_LOW = 0x02
FLAG_WATCHDOG_VENTED = 0x04
FLAG_SENSOR_FAULT = 0x08
FLAG_NAMES = {
    FLAG_OVERPRESSURE: "overpressure",
    FLAG_SUPPLY_LOW: "supply pressure low",
    FLAG_WATCHDOG_VENTED: "vented by the controller's own watchdog",
    FLAG_SENSOR_FAULT: "pressure sensor fault",
}
MAX_LINE = 128


def checksum(body: str) -> int:
    """XOR of the body's bytes (0..255)."""
    cs = 0
    for b in body.encode("ascii"):
        cs ^= b
    return cs


def encode_line(body: str) -> bytes:
    """`BODY*CS\\n` as bytes; the body must be printable ASCII without `*`."""
    if "*" in body or not body.isascii() or not body.isprintable():
        raise ValueError(f"invalid line body {body!r}")
    return f"{body}*{checksum(body):02X}\n".encode("ascii")


def decode_line(raw: bytes) -> str:
    """The body of one received line; raises `DeviceFrameError` for a malformed one."""
    text = raw.rstrip(b"\r\n")
    if len(raw) > MAX_LINE:
        raise DeviceFrameError(f"regulator line too long ({len(raw)} bytes): {raw[:40]!r}...")
    try:
        line = text.decode("ascii")
    except UnicodeDecodeError:
        raise DeviceFrameError(f"regulator line is not ASCII: {raw!r}") from None
    body, star, cs = line.rpartition("*")
    if not star or len(cs) != 2:
        raise DeviceFrameError(f"regulator line has no '*CS' checksum: {raw!r}")
    try:
        got = int(cs, 16)
    except ValueError:
        raise DeviceFrameError(f"regulator line checksum {cs!r} is not hex: {raw!r}") from None
    if got != checksum(body):
        raise DeviceFrameError(
            f"regulator line checksum mismatch (got {got:02X}, computed "
            f"{checksum(body):02X}): {raw!r}"
        )
    return body


def format_pressures(p: object) -> str:
    """Three pressures (kPa) as the protocol writes them."""
    return " ".join(f"{float(x):.2f}" for x in p)  # type: ignore[attr-defined]


def parse_floats(fields: list[str], n: int, what: str) -> list[float]:
    """`n` decimal numbers from `fields`, or `DeviceFrameError` naming `what`."""
    if len(fields) != n:
        raise DeviceFrameError(f"{what}: expected {n} numbers, got {fields!r}")
    try:
        return [float(f) for f in fields]
    except ValueError:
        raise DeviceFrameError(f"{what}: not numbers: {fields!r}") from None


def parse_flags(field: str, what: str) -> int:
    """A two-digit hex fault-flag field."""
    try:
        if len(field) != 2:
            raise ValueError
        return int(field, 16)
    except ValueError:
        raise DeviceFrameError(f"{what}: fault flags {field!r} are not two hex digits") from None


def describe_flags(flags: int) -> str:
    """The set flags as words ("" when none)."""
    names = [n for bit, n in FLAG_NAMES.items() if flags & bit]
    if flags & ~sum(FLAG_NAMES):
        names.append(f"unknown flags 0x{flags & ~sum(FLAG_NAMES):02X}")
    return ", ".join(names)


@dataclass(frozen=True)
class Reading:
    """A `P` reply: measured (3,) and setpoints (3,) kPa, fault flags."""

    measured: tuple[float, float, float]
    setpoint: tuple[float, float, float]
    flags: int


def parse_reading(body: str) -> Reading:
    """Parse `P m1 m2 m3 s1 s2 s3 FF`."""
    fields = body.split()
    if not fields or fields[0] != "P" or len(fields) != 8:
        raise DeviceFrameError(f"expected 'P m1 m2 m3 s1 s2 s3 FF', got {body!r}")
    v = parse_floats(fields[1:7], 6, "pressure reading")
    return Reading((v[0], v[1], v[2]), (v[3], v[4], v[5]), parse_flags(fields[7], "reading"))
