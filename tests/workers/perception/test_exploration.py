"""Exploration viewpoints: the initial set around home (stereo-ready, looking above the scene
too) and next-best views that never bring the arm near what has been seen."""

import itertools

import numpy as np
from scipy.spatial import cKDTree

from hyreach import DEFAULT_ARM
from hyreach.backbone import backbone_points
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from workers.perception.exploration import (
    SAFE_MARGIN,
    ExplorationSettings,
    camera_of,
    initial_viewpoints,
    next_best_views,
)

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0, 0, 0, 0])
ARM = DEFAULT_ARM


def test_initial_views_stay_in_the_home_region_and_some_look_above_the_scene():
    s = ExplorationSettings()
    u = initial_viewpoints(HOME, ARM, s)
    assert np.allclose(u[0], HOME)
    assert np.all((u >= ARM.actuation_lower) & (u <= ARM.actuation_upper))
    T = camera_of(u, ARM)
    c0 = T[0, :3, 3]
    assert np.all(np.linalg.norm(T[:, :3, 3] - c0, axis=1) <= s.region + 1e-9)
    pitch = np.degrees(np.arcsin(T[:, 2, 2]))  # the optical axis above (+) / below horizontal
    up = pitch > pitch[0] + 30
    assert up.sum() == s.up_columns and up[-s.up_columns :].all()
    # every view has a stereo partner 2-14 cm away with a similar optical axis
    for i in range(len(u)):
        b = np.linalg.norm(T[:, :3, 3] - T[i, :3, 3], axis=1)
        same = np.degrees(np.arccos(np.clip(T[:, :3, 2] @ T[i, :3, 2], -1, 1))) < 25
        assert np.any((b > 0.02) & (b < 0.14) & same)
    assert len(initial_viewpoints(HOME, ARM, ExplorationSettings(up_columns=0))) == len(u) - 3


def _grid_with_a_wall() -> OccupancyGrid:
    """Free space around home, unknown beyond x = 0.75, and an occupied wall 20 cm to the side of
    the home camera's line of sight, where views swinging sideways would put the arm."""
    grid = OccupancyGrid.empty(
        np.array([-0.45, -0.65, -0.04]), np.array([1.2, 0.65, 1.0]), 0.01, FREE
    )
    c = grid.centers(np.argwhere(np.ones(grid.shape, bool))).reshape(*grid.shape, 3)
    grid.states[c[..., 0] > 0.75] = UNKNOWN
    cam = camera_of(HOME, ARM)[0, :3, 3]
    wall = (np.abs(c[..., 1] - (cam[1] - 0.2)) < 0.01) & (c[..., 0] > cam[0] - 0.15)
    grid.states[wall & (c[..., 0] < 0.75) & (c[..., 2] > 0.0)] = OCCUPIED
    return grid


def test_next_best_views_keep_the_arm_clear_of_everything_seen():
    grid = _grid_with_a_wall()
    start = initial_viewpoints(HOME, ARM)[-1]
    views, gains = next_best_views(grid, HOME, HOME[None], ARM, 6, seed=3, start=start)
    assert len(views) > 0 and gains[0] > 0
    occ = grid.centers(np.argwhere(grid.states == OCCUPIED))
    tree = cKDTree(occ)
    path = [start, *views, HOME]  # from where the arm is, through the views, back home
    for a, b in itertools.pairwise(path):
        moves = a + np.linspace(0, 1, 40)[:, None] * (b - a)
        bb = backbone_points(moves, ARM)
        d, _ = tree.query(bb.points.reshape(-1, 3))
        clearance = d.reshape(len(moves), -1) - grid.voxel * np.sqrt(3) / 2
        assert np.all(clearance >= bb.radii[None] + SAFE_MARGIN - 0.005)
        # and above the table the arm stands on (z = 0), which this grid never saw
        column = np.hypot(bb.points[..., 0], bb.points[..., 1]) < 1e-3
        assert np.all(column | (bb.points[..., 2] >= bb.radii[None] + SAFE_MARGIN - 0.005))
