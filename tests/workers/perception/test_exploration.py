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
    UNSEEN_WEIGHT,
    ExplorationSettings,
    camera_of,
    initial_viewpoints,
    line_clear,
    look_ik,
    look_ik_batch,
    next_best_views,
    occlusion_weight,
)
from workers.perception.safe_moves import MAX_LEGS, SafeMoves, joint_paths, transit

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
    """Free space around home, unknown beyond x = 0.75, and an occupied wall 36 cm to the side of
    the home camera's line of sight, where views swinging sideways would put the arm (and the
    soft segment's reach)."""
    grid = OccupancyGrid.empty(
        np.array([-0.45, -0.65, -0.04]), np.array([1.2, 0.65, 1.0]), 0.01, FREE
    )
    c = grid.centers(np.argwhere(np.ones(grid.shape, bool))).reshape(*grid.shape, 3)
    grid.states[c[..., 0] > 0.75] = UNKNOWN
    cam = camera_of(HOME, ARM)[0, :3, 3]
    wall = (np.abs(c[..., 1] - (cam[1] - 0.36)) < 0.01) & (c[..., 0] > cam[0] - 0.15)
    grid.states[wall & (c[..., 0] < 0.75) & (c[..., 2] > 0.0)] = OCCUPIED
    return grid


def _legs(a: np.ndarray, b: np.ndarray, safe: SafeMoves) -> list[np.ndarray]:
    """Configurations along both ways (straight, each joint at its limit) of every step of the
    route from a to b."""
    ways = safe.route(a, b)
    assert ways is not None
    return [joint_paths(p, q, ARM, 40) for p, q in itertools.pairwise([a, *ways])]


def test_next_best_views_keep_the_arm_clear_of_everything_seen():
    grid = _grid_with_a_wall()
    start = initial_viewpoints(HOME, ARM)[-1]
    views, gains = next_best_views(grid, HOME, HOME[None], ARM, 6, seed=3, start=start)
    assert len(views) > 0 and gains[0] > 0
    occ = grid.centers(np.argwhere(grid.states == OCCUPIED))
    tree = cKDTree(occ)
    safe = SafeMoves(grid, ARM)
    n_rigid = ARM.backbone.n_rigid
    path = [start, *views, HOME]  # from where the arm is, through the views, back home
    for a, b in itertools.pairwise(path):
        for moves in _legs(a, b, safe):
            bb = backbone_points(moves, ARM)
            pts, radii = bb.points[:, :n_rigid], bb.radii[:n_rigid]
            d, _ = tree.query(pts.reshape(-1, 3))
            clearance = d.reshape(len(moves), -1) - grid.voxel * np.sqrt(3) / 2
            assert np.all(clearance >= radii[None] + SAFE_MARGIN - 0.005)
            # however the soft segment swings, it stays within its length of its base
            assert np.all(clearance[:, -1] >= ARM.soft.length + SAFE_MARGIN)
            # and above the table the arm stands on (z = 0), which this grid never saw
            column = np.hypot(pts[..., 0], pts[..., 1]) < 1e-3
            assert np.all(column | (pts[..., 2] >= radii[None] + SAFE_MARGIN - 0.005))
            assert np.all(pts[:, -1, 2] >= ARM.soft.length + SAFE_MARGIN)


def _board_with_a_hole() -> OccupancyGrid:
    """The `holes` layout: free space up to a board at x = 0.72 m with a 12 cm square hole
    (y -0.06..0.06, z 0.24..0.36), unknown behind it."""
    grid = OccupancyGrid.empty(
        np.array([-0.45, -0.65, -0.04]), np.array([1.2, 0.65, 1.0]), 0.01, FREE
    )
    c = grid.centers(np.argwhere(np.ones(grid.shape, bool))).reshape(*grid.shape, 3)
    board = (np.abs(c[..., 0] - 0.72) < 0.006) & (np.abs(c[..., 1]) < 0.3) & (c[..., 2] < 0.45)
    hole = (np.abs(c[..., 1]) < 0.06) & (np.abs(c[..., 2] - 0.30) < 0.06)
    grid.states[board & ~hole] = OCCUPIED
    grid.states[c[..., 0] > 0.726] = UNKNOWN
    return grid


def test_look_ik_batch_solves_each_problem_as_it_would_alone():
    rng = np.random.default_rng(4)
    c0 = camera_of(HOME, ARM)[0, :3, 3]
    positions = c0 + rng.uniform(-0.2, 0.2, (12, 3))
    looks = c0 + np.array([0.35, 0.0, 0.0]) + rng.uniform(-0.2, 0.2, (12, 3))
    starts = np.repeat(HOME[None], 12, axis=0)
    starts[6:, :5] += rng.normal(0.0, 0.3, (6, 5))  # some from elsewhere: different iterations
    u, res = look_ik_batch(starts, positions, looks, ARM)
    solo = [look_ik(a, p, q, ARM) for a, p, q in zip(starts, positions, looks, strict=True)]
    assert np.array_equal(u, np.array([s[0] for s in solo]))
    assert np.array_equal(res, [s[1] for s in solo])
    ok = res < 1e-3
    assert ok.sum() >= 6  # most are reachable from home's neighbourhood
    T = camera_of(u[ok], ARM)
    assert np.allclose(T[:, :3, 3], positions[ok], atol=2e-3)
    sight = looks[ok] - T[:, :3, 3]
    sight /= np.linalg.norm(sight, axis=1, keepdims=True)
    assert np.all(np.einsum("bi,bi->b", sight, T[:, :3, 2]) > np.cos(0.02))
    assert np.all((u >= ARM.actuation_lower) & (u <= ARM.actuation_upper))


def test_line_clear_stops_at_occupied_voxels_only():
    grid = _board_with_a_hole()
    assert line_clear(grid, [0.55, 0.0, 0.30], [0.85, 0.0, 0.30])  # through the hole
    assert not line_clear(grid, [0.55, 0.0, 0.10], [0.85, 0.0, 0.10])  # through the board
    assert line_clear(grid, [0.80, 0.0, 0.10], [0.90, 0.0, 0.10])  # unknown does not block


def test_occluded_space_outweighs_space_no_view_covered():
    grid = _board_with_a_hole()
    T = camera_of(HOME, ARM)[0]
    K, size = ARM.camera.K, (ARM.camera.width, ARM.camera.height)
    fix = T[:3, 3] + 0.35 * T[:3, 2]
    weight = occlusion_weight(grid, T[None], K, size, (fix, 0.3)).reshape(grid.shape)
    ahead = grid.index(T[:3, 3] + 0.40 * T[:3, 2])[0]  # behind the board, on the optical axis
    above = grid.index(fix + np.array([0.0, 0.0, 0.25]))[0]  # behind it, above the image
    free = grid.index(np.array([0.6, 0.0, 0.2]))[0]
    assert weight[tuple(ahead)] == 1.0
    assert weight[tuple(above)] == UNSEEN_WEIGHT
    assert weight[tuple(free)] == 0.0


def test_a_goal_search_looks_through_the_hole():
    """No view has found the goal: some next-best view looks through the hole at the occluded
    space behind the board (its optical axis crosses the board's plane inside the hole)."""
    grid = _board_with_a_hole()
    views, _ = next_best_views(grid, HOME, HOME[None], ARM, 6, seed=1)
    assert len(views)
    T = camera_of(views, ARM)
    c, d = T[:, :3, 3], T[:, :3, 2]
    t = (0.72 - c[:, 0]) / d[:, 0]
    hit = c + t[:, None] * d
    through = (t > 0) & (np.abs(hit[:, 1]) < 0.06) & (np.abs(hit[:, 2] - 0.30) < 0.06)
    assert through.any()


# two initial views (the grid's corner and the first looking above the scene): the straight move
# between them keeps the arm high, but driving each joint at its own limit (the simulator's
# controllers) turns the shoulder first and then the wrist, through the table
CORNER = np.array([2.305, -1.925, 1.933, -2.09, -0.781, 0.176, 0, 0, 0])
LOOK_UP = np.array([3.069, -0.985, 2.465, -5.008, -1.677, 0.0, 0, 0, 0])


def test_a_move_is_checked_both_ways_the_joints_may_go():
    ways = joint_paths(CORNER, LOOK_UP, ARM, 50)
    assert np.allclose(ways[0], CORNER) and np.allclose(ways[-1], LOOK_UP)
    own = ways[50:, :6]
    assert np.all(np.diff(own, axis=0) * np.sign(LOOK_UP[:6] - CORNER[:6]) >= -1e-12)  # monotone
    low = backbone_points(ways, ARM).points[:, ARM.backbone.n_rigid :, 2].min(axis=1)
    assert low[:50].min() > 0.2 and low[50:].min() < 0.0  # the line is high, the other is not
    safe = SafeMoves(None, ARM)
    assert not safe.leg(CORNER, LOOK_UP)
    route = safe.route(CORNER, LOOK_UP)  # steps along the line, each clear both ways
    assert route is not None and len(route) > 1 and np.allclose(route[-1], LOOK_UP)
    assert all(safe.leg(a, b) for a, b in itertools.pairwise([CORNER, *route]))
    assert safe.move(CORNER, LOOK_UP)


def test_initial_views_keep_the_soft_segments_reach_above_the_table():
    """However the soft segment swings on the way (it strays by up to its arc length), the
    initial tour (home, the views, home) keeps it and the rigid links off the table."""
    views = initial_viewpoints(HOME, ARM)
    assert len(views) == 16  # none was lost to the check
    safe = SafeMoves(None, ARM)
    n_rigid = ARM.backbone.n_rigid
    for a, b in itertools.pairwise([*views, HOME]):
        for moves in _legs(a, b, safe):
            pts = backbone_points(moves, ARM).points[:, :n_rigid]
            assert np.all(pts[:, -1, 2] >= ARM.soft.length + ARM.soft.radius + SAFE_MARGIN)
            assert np.all(pts[:, 1:, 2] > SAFE_MARGIN)


def test_transit_follows_the_line_where_no_checked_way_is_known():
    wall = _grid_with_a_wall()
    safe = SafeMoves(wall, ARM)
    far = HOME.copy()
    far[0] -= 1.2  # swings the arm into the wall
    assert safe.route(HOME, far) is None
    ways = transit(HOME, far, safe)
    assert len(ways) == MAX_LEGS and np.allclose(ways[-1], far)
    assert np.abs(np.diff(np.vstack([HOME, ways]), axis=0)).max() <= 1.2 / MAX_LEGS + 1e-12
