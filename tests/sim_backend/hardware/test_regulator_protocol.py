"""The pressure controller's line protocol: checksums, malformed lines, readings."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_backend.hardware import DeviceFrameError
from sim_backend.hardware.regulator_protocol import (
    FLAG_OVERPRESSURE,
    decode_line,
    describe_flags,
    encode_line,
    parse_reading,
)

BODY = st.text(st.characters(min_codepoint=32, max_codepoint=126, exclude_characters="*"),
               min_size=1, max_size=60)  # fmt: skip


@given(BODY)
def test_every_line_round_trips(body):
    assert decode_line(encode_line(body)) == body


def test_known_checksum():
    assert encode_line("GET") == b"GET*56\n"  # G ^ E ^ T = 0x47 ^ 0x45 ^ 0x54 = 0x56


@pytest.mark.parametrize(
    ("raw", "match"),
    [
        (b"GET*57\n", "checksum mismatch"),
        (b"GET\n", "no '\\*CS' checksum"),
        (b"GET*ZZ\n", "not hex"),
        (b"G\xffT*00\n", "not ASCII"),
        (b"X" * 200 + b"\n", "too long"),
    ],
)
def test_malformed_lines_are_rejected(raw, match):
    with pytest.raises(DeviceFrameError, match=match):
        decode_line(raw)


def test_reading_and_flags():
    r = parse_reading("P 10.00 0.50 0.00 10.00 0.00 0.00 01")
    assert r.measured == (10.0, 0.5, 0.0) and r.flags == FLAG_OVERPRESSURE
    assert describe_flags(r.flags) == "overpressure"
    with pytest.raises(DeviceFrameError, match="expected 'P"):
        parse_reading("P 10.00 0.50")
    with pytest.raises(DeviceFrameError, match="fault flags"):
        parse_reading("P 1 2 3 4 5 6 X")
