"""Actuation validation and clipping."""

import numpy as np
import pytest

from hyreach import DEFAULT_ARM, LimitError, clip_actuation


def test_in_range_is_untouched():
    u = np.array([0.1, -1.0, 1.0, -1.5, 0.2, 0.0, 10.0, 20.0, 30.0])
    r = clip_actuation(u, DEFAULT_ARM.actuation_lower, DEFAULT_ARM.actuation_upper)
    np.testing.assert_array_equal(r.applied, u)
    assert not r.any_clipped and r.describe() == ""


def test_out_of_range_is_clipped_and_named():
    u = np.array([10.0, 0, -4.0, 0, 0, 0, -5.0, 50.0, 250.0])
    r = clip_actuation(u, DEFAULT_ARM.actuation_lower, DEFAULT_ARM.actuation_upper)
    assert r.applied[0] == pytest.approx(2 * np.pi) and r.applied[2] == pytest.approx(-np.pi)
    assert r.applied[6] == 0.0 and r.applied[8] == DEFAULT_ARM.soft.pressure_max
    np.testing.assert_array_equal(r.clipped, [1, 0, 1, 0, 0, 0, 1, 0, 1])
    assert r.describe() == "shoulder_pan, elbow, chamber_1, chamber_3"


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.zeros(8), "9 entries"),
        (np.zeros((3, 3)), "9 entries"),
        ([0, 0, 0, 0, 0, 0, 0, 0, float("nan")], "non-finite entries: chamber_3"),
        ("abc", "9 numbers"),
    ],
)
def test_malformed_input_is_refused(bad, message):
    with pytest.raises(LimitError, match=message):
        clip_actuation(bad, DEFAULT_ARM.actuation_lower, DEFAULT_ARM.actuation_upper)
