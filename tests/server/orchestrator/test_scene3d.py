"""The operator page's 3-D artifact: every part survives encode -> decode exactly, arrays are
aligned for the browser's typed views, and the big parts are capped."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hyreach.arm_description import DEFAULT_ARM, N_ACTUATIONS
from hyreach.backbone import backbone_points, tip_pose
from hyreach.goals import GoalCandidate
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from hyreach.state import CameraView
from server.orchestrator.scene3d import MAX_POINTS, MAX_UNKNOWN, Scene3D, decode
from workers.perception.cloud import PointCloud
from workers.perception.messages import DetectionReply, Target


def _grid(rng: np.random.Generator) -> OccupancyGrid:
    grid = OccupancyGrid.empty([0.2, -0.4, 0.0], [1.0, 0.4, 0.6], 0.01, fill=FREE)
    states = rng.choice([UNKNOWN, FREE, OCCUPIED], size=grid.states.shape, p=[0.2, 0.7, 0.1])
    return OccupancyGrid(states.astype(np.uint8), grid.origin, grid.voxel)


def _view(x: float) -> CameraView:
    T = np.eye(4)
    T[:3, 3] = [x, 0.0, 0.5]
    return CameraView(np.zeros((4, 4, 3), np.uint8), T, np.eye(3), 0.0)


def _scene(n_points: int) -> tuple[Scene3D, OccupancyGrid, PointCloud, np.ndarray]:
    rng = np.random.default_rng(3)
    grid = _grid(rng)
    pts = rng.uniform([0.2, -0.4, 0.0], [1.0, 0.4, 0.6], (n_points, 3))
    cloud = PointCloud(pts, rng.integers(0, 255, (n_points, 3)), np.ones(n_points))
    model = Scene3D()
    model.reconstruction(cloud, grid, [_view(0.3), _view(0.4)])
    target = Target(
        label="red apple",
        position=(0.8, 0.0, 0.1),
        radius=0.035,
        confidence=0.9,
        n_views=5,
        n_points=300,
    )
    cands = [GoalCandidate(position=(0.76, 0.0, 0.1), approach=(1.0, 0.0, 0.0))]
    touch = [GoalCandidate(position=(0.8, 0.0, 0.14), approach=(0.0, 0.0, -1.0))]
    model.detection(
        DetectionReply(
            found=True,
            query="the red apple",
            label="red apple",
            target=target,
            candidates=cands,
            touch=touch,
        )
    )
    waypoints = np.linspace(np.zeros(N_ACTUATIONS), np.full(N_ACTUATIONS, 0.3), 11)
    model.plan(waypoints, tip_pose(waypoints, DEFAULT_ARM))
    model.executed(tip_pose(waypoints, DEFAULT_ARM)[:, :3, 3] + 0.001)
    return model, grid, cloud, waypoints


def test_every_part_survives_the_round_trip() -> None:
    model, grid, cloud, waypoints = _scene(5000)
    data = model.encode()
    meta, arrays = decode(data)
    assert meta["stage"] == "execution"
    assert meta["grid"] == {
        "origin": [float(x) for x in grid.origin],
        "voxel": 0.01,
        "shape": list(grid.states.shape),
    }
    assert np.allclose(arrays["cloud_xyz"], cloud.points, atol=1e-6)
    assert np.array_equal(arrays["cloud_rgb"], cloud.colors)
    assert np.array_equal(arrays["occupied"], np.argwhere(grid.states == OCCUPIED))
    unknown = np.argwhere(grid.states == UNKNOWN)
    assert meta["unknown_total"] == len(unknown) > MAX_UNKNOWN
    assert len(arrays["unknown"]) == MAX_UNKNOWN
    assert all(grid.states[tuple(i)] == UNKNOWN for i in arrays["unknown"][::997])
    assert np.allclose(arrays["cameras"], [[0.3, 0, 0.5], [0.4, 0, 0.5]])
    assert meta["target"]["label"] == "red apple" and meta["target"]["radius"] == 0.035
    assert np.allclose(arrays["candidates"], [[0.76, 0, 0.1, 1, 0, 0], [0.8, 0, 0.14, 0, 0, -1]])
    assert np.allclose(arrays["planned_tip"], tip_pose(waypoints, DEFAULT_ARM)[:, :3, 3], atol=1e-6)
    bb = backbone_points(waypoints[[0, 2, 4, 6, 8, 10]], DEFAULT_ARM)
    assert arrays["backbone"].shape == bb.points.shape
    assert np.allclose(arrays["backbone"], bb.points, atol=1e-5)
    assert np.array_equal(arrays["backbone_soft"].astype(bool), bb.is_soft)
    assert arrays["executed_tip"].shape == (11, 3)


def test_arrays_are_aligned_for_typed_views() -> None:
    """A Float32Array over the buffer needs its offset a multiple of 4: the header and every
    array are padded so."""
    data = _scene(777)[0].encode()
    n = int.from_bytes(data[4:8], "little")
    assert n % 4 == 0
    for name, spec in json.loads(data[8 : 8 + n])["arrays"].items():
        assert spec["offset"] % 4 == 0, name


def test_the_cloud_is_capped_evenly() -> None:
    model = _scene(MAX_POINTS + 12345)[0]
    _, arrays = decode(model.encode())
    xyz = arrays["cloud_xyz"]
    assert len(xyz) == MAX_POINTS
    assert len(np.unique(xyz, axis=0)) == MAX_POINTS  # an even subsample, no point twice


def test_a_new_plan_drops_the_old_execution_and_garbage_is_refused() -> None:
    model, *_ = _scene(100)
    model.plan(np.zeros((3, N_ACTUATIONS)), tip_pose(np.zeros((3, N_ACTUATIONS)), DEFAULT_ARM))
    meta, arrays = decode(model.encode())
    assert meta["stage"] == "plan" and "executed_tip" not in arrays
    with pytest.raises(ValueError, match="not a scene3d"):
        decode(b"PNG\x00" + bytes(20))
