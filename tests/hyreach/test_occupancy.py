"""Occupancy grid lookups, distance field and persistence."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import ConfigError
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def _grid() -> OccupancyGrid:
    g = OccupancyGrid.empty([0, 0, 0], [0.5, 0.4, 0.3], 0.01, fill=FREE)
    g.states[20:25, 10:15, 5:10] = OCCUPIED
    g.states[40:, :, :] = UNKNOWN
    return g


def test_shape_bounds_and_counts():
    g = _grid()
    assert g.shape == (50, 40, 30)
    np.testing.assert_allclose(g.upper, [0.5, 0.4, 0.3])
    assert g.counts()["occupied"] == 125


def test_lookup_and_blocked_policies():
    g = _grid()
    pts = np.array([[0.225, 0.125, 0.075], [0.1, 0.1, 0.1], [0.45, 0.1, 0.1], [2.0, 0, 0]])
    np.testing.assert_array_equal(g.lookup(pts), [OCCUPIED, FREE, UNKNOWN, UNKNOWN])
    np.testing.assert_array_equal(g.blocked(pts, "occupied"), [True, False, True, True])
    np.testing.assert_array_equal(g.blocked(pts, "free"), [True, False, False, False])
    # any batch shape
    assert g.lookup(np.zeros((2, 3, 4, 3))).shape == (2, 3, 4)


@settings(max_examples=40)
@given(st.tuples(st.floats(0.0, 0.39), st.floats(0.0, 0.39), st.floats(0.0, 0.29)))
def test_clearance_never_overstates_the_distance(p):
    g = _grid()
    clear = g.clearance("free")
    idx, inside = g.index(np.array(p))
    assert inside
    c = clear[tuple(idx)]
    occ = np.argwhere(g.states == OCCUPIED)
    lo = g.origin + occ * g.voxel
    hi = lo + g.voxel
    centre = g.centers(idx)
    true = np.min(np.linalg.norm(np.maximum(np.maximum(lo - centre, centre - hi), 0), axis=1))
    assert c <= true + 1e-9
    assert c >= true - g.voxel * np.sqrt(3)  # and it is tight to within a voxel diagonal


def test_round_trip(tmp_path):
    g = _grid()
    p = g.save(tmp_path / "g.npz")
    h = OccupancyGrid.load(p)
    np.testing.assert_array_equal(h.states, g.states)
    np.testing.assert_allclose(h.origin, g.origin)
    assert h.voxel == g.voxel


def test_bad_inputs_are_named(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        OccupancyGrid.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a grid")
    with pytest.raises(ConfigError, match=r"junk\.npz"):
        OccupancyGrid.load(tmp_path / "junk.npz")
    with pytest.raises(ConfigError, match="voxel"):
        OccupancyGrid(np.zeros((2, 2, 2), np.uint8), np.zeros(3), -1.0)
    with pytest.raises(ConfigError, match="lower < upper"):
        OccupancyGrid.empty([0, 0, 0], [0, 1, 1], 0.01)
