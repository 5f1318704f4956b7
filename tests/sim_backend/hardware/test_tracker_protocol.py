"""The tracker's binary frame: round trips, CRC, resynchronisation after line noise."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.se3 import axis_angle_to_matrix
from sim_backend.hardware import DeviceFrameError
from sim_backend.hardware.tracker_protocol import (
    FRAME_SIZE,
    FrameParser,
    crc16_ccitt,
    decode_frame,
    encode_frame,
)


def _pose(rotvec, p):
    T = np.eye(4)
    T[:3, :3] = axis_angle_to_matrix(np.asarray(rotvec))
    T[:3, 3] = p
    return T


def test_crc_check_value():
    assert crc16_ccitt(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE's published check value


vec = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)


@settings(max_examples=50, deadline=None)
@given(vec, vec, st.integers(0, 2**32 - 1))
def test_frames_round_trip_to_float32_precision(rotvec, p, seq):
    T = _pose(rotvec, p)
    f = decode_frame(encode_frame(T, seq, 123456))
    assert f.valid and f.sequence == seq and f.device_time_us == 123456
    np.testing.assert_allclose(f.T_tracker_sensor, T, atol=2e-6)


def test_bad_frames_are_rejected_with_a_reason():
    good = encode_frame(_pose([0.1, 0.2, 0.3], [0.1, 0.2, 0.3]), 1, 0)
    bad_crc = good[:20] + bytes([good[20] ^ 1]) + good[21:]
    with pytest.raises(DeviceFrameError, match="CRC mismatch"):
        decode_frame(bad_crc)
    with pytest.raises(DeviceFrameError, match="sync"):
        decode_frame(b"\x00\x00" + good[2:])
    with pytest.raises(DeviceFrameError, match="46 bytes"):
        decode_frame(good[:-1])


def test_parser_resynchronises_after_noise_and_bad_frames():
    frames = [encode_frame(_pose([0, 0, 0.1 * i], [i, 0, 0]), i, i) for i in range(4)]
    corrupt = frames[1][:30] + bytes([frames[1][30] ^ 0xFF]) + frames[1][31:]
    stream = b"\x13\x37" + frames[0] + corrupt + frames[2] + frames[3]
    parser = FrameParser()
    out = []
    for i in range(0, len(stream), 7):  # arbitrary chunking, as a serial port delivers it
        out += parser.feed(stream[i : i + 7])
    errors = [o for o in out if isinstance(o, DeviceFrameError)]
    seqs = [o.sequence for o in out if not isinstance(o, DeviceFrameError)]
    assert seqs == [0, 2, 3]
    assert len(errors) == 2 and "junk" in str(errors[0]) and "CRC" in str(errors[1])
    assert len(stream) == 2 + 4 * FRAME_SIZE
