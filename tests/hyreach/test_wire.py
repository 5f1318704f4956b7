"""The binary message frame."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from hyreach.wire import WireError, pack, unpack


@given(
    arrays(
        st.sampled_from([np.float64, np.float32, np.uint8, np.int32, np.int64, np.bool_]),
        array_shapes(min_dims=0, max_dims=4, max_side=5),
    )
)
def test_arrays_round_trip_exactly(a):
    kind, body, arrays_ = unpack(pack("t", {"x": 1}, {"a": a, "b": np.arange(3.0)}))
    assert kind == "t" and body == {"x": 1}
    np.testing.assert_array_equal(arrays_["a"], a)
    assert arrays_["a"].dtype == a.dtype and arrays_["a"].shape == a.shape


def test_bad_frames_are_named():
    good = pack("t", {}, {"a": np.zeros(4)})
    with pytest.raises(WireError, match="magic"):
        unpack(b"nope" + good[4:])
    with pytest.raises(WireError, match="past the end"):
        unpack(good[:-8])
    with pytest.raises(WireError, match="header length"):
        unpack(good[:4] + b"\xff\xff\xff\x00" + good[8:])
    with pytest.raises(WireError, match="unsupported dtype"):
        pack("t", {}, {"o": np.array([object()])})
