"""The compiled feasibility checker against a plain numpy reference, and its modes."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM, LimitError, backbone_points, tip_pose
from hyreach.occupancy import FREE, OCCUPIED, OccupancyGrid
from hyreach.rigid_fk import rigid_fk
from workers.planning.checker import FeasibilityChecker
from workers.planning.problem import HOME


def _random_configs(n, seed):
    rng = np.random.default_rng(seed)
    u = np.asarray(HOME) + np.c_[rng.uniform(-0.8, 0.8, (n, 6)), np.zeros((n, 3))]
    u[:, 6:] = rng.uniform(0, 100, (n, 3))
    return u


def test_points_mode_counts_soft_backbone_points_in_occupied_voxels(scene_grids):
    _, grid = scene_grids["clutter"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, tau=5, mode="points")
    u = _random_configs(400, 1)
    _, soft = checker.counts(u)
    bb = backbone_points(u, DEFAULT_ARM)
    # outside the grid is unknown, and unknown counts as occupied by default
    ref = grid.blocked(bb.points[:, bb.is_soft], "occupied").sum(axis=1)
    np.testing.assert_array_equal(soft, ref)
    assert ref.max() > 0  # the sample does touch things


def test_rigid_capsules_are_checked_conservatively(scene_grids):
    _, grid = scene_grids["obstacle"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM)
    u = _random_configs(200, 2)
    rigid, _ = checker.counts(u)
    # reference: the true distance from the rigid polyline (dense) to occupied voxel centres
    occ = grid.centers(np.argwhere(grid.states == OCCUPIED))
    from scipy.spatial import cKDTree

    tree = cKDTree(occ)
    frames = rigid_fk(u[:, :6], DEFAULT_ARM)
    pts = frames[:, :, :3, 3]
    soft_base = pts[:, 6] + frames[:, 6, :3, 2] * DEFAULT_ARM.rigid.mount_length
    poly = np.concatenate([pts, soft_base[:, None]], axis=1)
    radii = DEFAULT_ARM.rigid.link_radii
    t = np.linspace(0, 1, 25)[None, :, None]
    touching = np.zeros(len(u), dtype=bool)
    for s in range(1, 7):
        seg = poly[:, s, None] + t * (poly[:, s + 1, None] - poly[:, s, None])  # (B, 60, 3)
        d, _ = tree.query(seg.reshape(-1, 3))
        touching |= (d.reshape(len(u), -1) - grid.voxel * np.sqrt(3) / 2 < radii[s]).any(axis=1)
    assert touching.any()
    assert np.all(rigid[touching] > 0)  # whatever truly touches is reported (no false "clear")


def test_no_shape_ignores_the_backbone():
    grid = OccupancyGrid.empty([-0.5, -0.7, -0.05], [1.2, 0.7, 1.0], 0.01, fill=FREE)
    u = np.asarray(HOME, float)
    bb = backbone_points(u, DEFAULT_ARM)
    # a slab across the middle of the soft segment, clear of the tip
    mid = bb.points[0, bb.is_soft][12]
    idx, _ = grid.index(mid)
    grid.states[idx[0] - 3 : idx[0] + 4, idx[1] - 3 : idx[1] + 4, idx[2] - 3 : idx[2] + 4] = (
        OCCUPIED
    )
    ours = FeasibilityChecker(grid, DEFAULT_ARM, tau=2, mode="points")
    no_shape = FeasibilityChecker(grid, DEFAULT_ARM, mode="tip")
    assert not ours.feasible(u)[0]
    assert no_shape.feasible(u)[0]
    # ...but a blocked tip is still seen
    tip = tip_pose(u, DEFAULT_ARM)[0, :3, 3]
    j, _ = grid.index(tip)
    grid2 = OccupancyGrid(grid.states.copy(), grid.origin, grid.voxel)
    grid2.states[tuple(j)] = OCCUPIED
    assert not FeasibilityChecker(grid2, DEFAULT_ARM, mode="tip").feasible(u)[0]


def test_rigid_only_makes_the_segment_strict(scene_grids):
    _, grid = scene_grids["clutter"]
    u = _random_configs(400, 3)
    ours = FeasibilityChecker(grid, DEFAULT_ARM, tau=10, mode="points").check(u)
    strict = FeasibilityChecker(grid, DEFAULT_ARM, rigid_only=True).check(u)
    assert not np.any(strict.feasible & ~ours.feasible)
    assert np.any(ours.feasible & ~strict.feasible)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 25))
def test_tau_is_a_monotone_budget(tau):
    grid = OccupancyGrid.empty([-0.5, -0.7, -0.05], [1.2, 0.7, 1.0], 0.02, fill=FREE)
    grid.states[60:, :, :20] = OCCUPIED
    u = _random_configs(200, 4)
    lo = FeasibilityChecker(grid, DEFAULT_ARM, tau=tau).check(u)
    want = (lo.rigid_hits == 0) & (lo.soft_hits <= tau) & (lo.soft_inside == 0)
    assert np.all(lo.feasible == want & ~lo.self_collides)
    pts = FeasibilityChecker(grid, DEFAULT_ARM, tau=tau, mode="points").check(u)
    want = (pts.rigid_hits == 0) & (pts.soft_hits <= tau) & ~pts.self_collides
    assert np.all(pts.feasible == want)


def test_bad_inputs_are_refused(scene_grids):
    _, grid = scene_grids["open"]
    with pytest.raises(LimitError, match="tau"):
        FeasibilityChecker(grid, DEFAULT_ARM, tau=26)
    checker = FeasibilityChecker(grid, DEFAULT_ARM)
    with pytest.raises(LimitError, match="shape"):
        checker.check(np.zeros((2, 8)))
    with pytest.raises(LimitError, match="finite"):
        checker.check(np.full(9, np.nan))


def test_chunk_skipping_changes_no_count(scene_grids):
    _, grid = scene_grids["clutter"]
    rng = np.random.default_rng(5)
    u = np.asarray(HOME) + np.c_[rng.uniform(-1.2, 1.2, (5000, 6)), np.zeros((5000, 3))]
    u[:, 6:] = rng.uniform(0, 100, (5000, 3))
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.004)
    fast = checker.counts(u)[0].copy()
    checker._group_need[:] = np.inf  # never skip a chunk
    slow = checker.counts(u)[0]
    np.testing.assert_array_equal(fast, slow)
    assert 0 < (fast > 0).mean() < 1


def test_unknown_space_counts_for_the_soft_segment_only_when_asked():
    u = np.asarray(HOME, dtype=float)
    grid = OccupancyGrid.empty(np.array([-0.5, -0.7, -0.1]), np.array([1.3, 0.7, 1.0]), 0.01, FREE)
    bb = backbone_points(u, DEFAULT_ARM)
    soft = bb.points[0, bb.is_soft][-10:]  # the distal part, clear of the rigid links' margins
    idx, inside = grid.index(soft)
    assert inside.all()
    grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] = 0  # those voxels: unknown
    strict = FeasibilityChecker(grid, DEFAULT_ARM, tau=25, soft_unknown="occupied")
    lenient = FeasibilityChecker(grid, DEFAULT_ARM, tau=25, soft_unknown="free")
    assert not strict.feasible(u[None])[0]
    assert lenient.feasible(u[None])[0]
    rigid_only = FeasibilityChecker(grid, DEFAULT_ARM, rigid_only=True, soft_unknown="free")
    assert not rigid_only.feasible(u[None])[0]  # a rigid arm keeps to known space


@pytest.mark.parametrize(
    "options",
    [{}, {"mode": "points"}, {"mode": "tip"}, {"rigid_only": True}, {"tau": 0}, {"tau": 12}],
    ids=str,
)
def test_feasible_stops_early_with_the_same_verdict(scene_grids, options):
    """`feasible` ends counting once the verdict is decided; it must agree with `check`'s
    exact counts on every configuration."""
    _, grid = scene_grids["clutter"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.004, **options)
    u = _random_configs(4000, 11)
    exact = checker.check(u)
    np.testing.assert_array_equal(checker.feasible(u), exact.feasible)
    assert 0.05 < exact.feasible.mean() < 0.95


@pytest.mark.parametrize(
    "options", [{}, {"mode": "points"}, {"mode": "tip"}, {"rigid_only": True}], ids=str
)
def test_checking_without_the_margin_is_a_checker_built_without_it(scene_grids, options):
    _, grid = scene_grids["holes"]
    with_margin = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.004, **options)
    without = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.0, **options)
    u = _random_configs(3000, 12)
    a, b = with_margin.check(u, margin=False), without.check(u)
    np.testing.assert_array_equal(a.rigid_hits, b.rigid_hits)
    np.testing.assert_array_equal(a.soft_hits, b.soft_hits)
    np.testing.assert_array_equal(a.soft_inside, b.soft_inside)
    np.testing.assert_array_equal(a.self_collides, b.self_collides)
    np.testing.assert_array_equal(with_margin.feasible(u, margin=False), b.feasible)
    assert with_margin.feasible(u).sum() < b.feasible.sum()  # the margin is stricter


def _free_grid() -> OccupancyGrid:
    return OccupancyGrid.empty([-1.3, -1.3, -0.4], [1.3, 1.3, 1.5], 0.05, fill=FREE)


# the wrist folded back so that the bent soft segment lies across the forearm
FOLD = np.array([2.614, -2.106, 2.339, 0.244, -2.323, 1.185, 27.905, 37.305, 96.909])


def _edge_through_the_fold(checker: FeasibilityChecker) -> tuple[np.ndarray, np.ndarray]:
    """Two feasible configurations whose straight edge passes through FOLD (its middle)."""
    for step in np.linspace(0.05, 1.5, 30):
        d = np.zeros(9)
        d[3] = step  # wrist 1
        a, b = FOLD - d, FOLD + d
        if checker.feasible(np.stack([a, b])).all():
            return a, b
    raise AssertionError("no clear ends found around the fold")


@pytest.mark.parametrize("options", [{}, {"mode": "points"}, {"mode": "tip"}, {"rigid_only": True}])
def test_a_self_colliding_configuration_is_infeasible(options):
    grid = _free_grid()
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.004, **options)
    lenient = FeasibilityChecker(
        grid, DEFAULT_ARM, motion_margin=0.004, self_collision=False, **options
    )
    home = np.asarray(HOME, float)
    r = checker.check(np.stack([home, FOLD]))
    assert r.feasible.tolist() == [True, False]
    assert r.self_collides.tolist() == [False, True]
    assert r.rigid_hits.tolist() == [0, 0]  # nothing else is in the way
    assert checker.feasible(np.stack([home, FOLD])).tolist() == [True, False]
    assert lenient.feasible(FOLD)[0]
    a, b = _edge_through_the_fold(checker)
    ok, _ = checker.edges(a[None], b[None], np.array([50]))
    assert not ok[0]  # the certificate does not step over the collision
    assert lenient.edges(a[None], b[None], np.array([50]))[0][0]


def test_certified_edges_keep_the_arm_apart_all_along():
    """Edges the margin certifies stay clear of self-collision at 300 evenly spaced
    configurations, checked without the margin."""
    checker = FeasibilityChecker(_free_grid(), DEFAULT_ARM, motion_margin=0.004)
    rng = np.random.default_rng(21)
    a = np.asarray(HOME) + np.c_[rng.uniform(-1.5, 1.5, (600, 6)), np.zeros((600, 3))]
    a[:, 6:] = rng.uniform(0, 100, (600, 3))
    b = a + np.c_[rng.normal(0, 0.4, (600, 6)), rng.normal(0, 30, (600, 3))]
    b[:, 6:] = np.clip(b[:, 6:], 0, 100)
    keep = checker.feasible(a) & checker.feasible(b)
    a, b = a[keep], b[keep]
    ok, _ = checker.edges(a, b, np.full(len(a), 2))
    t = np.linspace(0, 1, 300)[:, None]
    for e in np.flatnonzero(ok):
        line = a[e] + t * (b[e] - a[e])
        assert not checker.check(line, margin=False).self_collides.any()
    assert 0 < ok.mean() < 1
    along = [checker.check(a[e] + t * (b[e] - a[e]), margin=False) for e in np.flatnonzero(~ok)]
    assert any(r.self_collides.any() for r in along)  # some edges were refused for it


def _board_and_ball(gap_m: float, ball_r: float = 0.03):
    """A board of one voxel (x 0..0.01 m) and a ball of radius `ball_r` m whose surface lies
    `gap_m` behind it, in a 1 cm grid: (grid, ball centre, board mask, ball mask)."""
    grid = OccupancyGrid(
        np.full((30, 30, 30), FREE, np.uint8), np.array([-0.1, -0.15, -0.15]), 0.01
    )
    centres = grid.centers(np.argwhere(np.ones(grid.shape, bool))).reshape(30, 30, 30, 3)
    c = np.array([0.01 + gap_m + ball_r, 0.0, 0.0])
    board = np.abs(centres[..., 0] - 0.005) < 0.004
    ball = np.linalg.norm(centres - c, axis=-1) <= ball_r
    grid.states[board | ball] = OCCUPIED
    return grid, c, board, ball


def test_carving_frees_the_goal_but_not_a_board_near_it():
    """The goal 1 cm behind a thin board, its radius underestimated by 1 cm: the carve ball
    (radius + 2 cm margin) reaches into the board, yet only the goal's own voxels are freed,
    all of them (those outside the underestimated radius too)."""
    from workers.planning.checker import carved_voxels

    grid, c, board, ball = _board_and_ball(0.01)
    sel = carved_voxels(grid, (c, 0.02 + 0.02, 0.02))
    freed = np.zeros(grid.shape, bool)
    freed[tuple(sel.T)] = True
    d_board = np.linalg.norm(grid.centers(np.argwhere(board)) - c, axis=1)
    assert (d_board <= 0.04 + 0.01).any()  # the ball does reach into the board
    assert not (freed & board).any()
    assert (freed | ~ball).all()  # every goal voxel freed
    # a (centre, radius) ball keeps the old meaning: everything within the radius + a voxel
    sel2 = carved_voxels(grid, (c, 0.04))
    freed2 = np.zeros(grid.shape, bool)
    freed2[tuple(sel2.T)] = True
    assert (freed2 & board).any()


def test_a_board_joined_to_the_goal_is_freed_only_inside_the_core():
    """The goal touching the board in the grid (no gap), its radius overestimated by 0.7 cm:
    the goal's voxels are freed, the board's only within the core; the board's voxels beyond
    it, which a planned tip would have to pass through, stay occupied."""
    from workers.planning.checker import carved_voxels

    grid, c, board, ball = _board_and_ball(0.0)
    core = 0.03 + 0.007
    sel = carved_voxels(grid, (c, core + 0.02, core))
    freed = np.zeros(grid.shape, bool)
    freed[tuple(sel.T)] = True
    d = np.linalg.norm(grid.centers(np.argwhere(np.ones(grid.shape, bool))) - c, axis=1)
    in_core = d.reshape(grid.shape) <= core + np.sqrt(3) / 2 * grid.voxel
    assert (board & ~in_core & (d.reshape(grid.shape) <= core + 0.03)).any()  # in the ball
    assert not (freed & board & ~in_core).any()
    assert (freed | ~ball).all()  # every goal voxel freed


@pytest.mark.parametrize(
    "options", [{}, {"mode": "points"}, {"mode": "tip"}, {"rigid_only": True}], ids=str
)
def test_a_displaced_check_without_a_shift_is_the_model_check(scene_grids, options):
    """`check_displaced` reads the soft samples in Python; with no shift its counts and verdict
    are the compiled check's, in every mode."""
    _, grid = scene_grids["clutter"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.004, **options)
    u = _random_configs(600, 21)
    exact, shifted = checker.check(u), checker.check_displaced(u, np.zeros(3))
    np.testing.assert_array_equal(shifted.soft_hits, exact.soft_hits)
    np.testing.assert_array_equal(shifted.soft_inside, exact.soft_inside)
    np.testing.assert_array_equal(shifted.rigid_hits, exact.rigid_hits)
    np.testing.assert_array_equal(shifted.feasible, exact.feasible)


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
@example(0.0, 0.0, 0.06)  # the tip sample in the voxel
@example(0.0, 0.0, 0.0)  # the model's tip, 6 cm below it
def test_a_shift_moves_the_tip_sample_and_not_the_base(dx, dy, dz):
    """The displacement grows from nothing at the segment's base to the whole shift at its tip:
    in a grid free but for one voxel, only a shift that brings the tip sample into that voxel's
    reach makes it touch, and the rigid links never see it."""
    u = np.asarray(HOME, float)[None]
    shift = np.array([dx, dy, dz])
    tip = tip_pose(u, DEFAULT_ARM)[0, :3, 3]
    grid = OccupancyGrid.empty(tip - 0.6, tip + 0.6, 0.01, FREE)
    idx, _ = grid.index(tip + np.array([0.0, 0.0, 0.06]))
    grid.states[tuple(idx)] = OCCUPIED
    checker = FeasibilityChecker(grid, DEFAULT_ARM, mode="tip")
    res = checker.check_displaced(u, shift)
    assert res.rigid_hits[0] == 0
    near = checker.soft_clearance((tip + shift)[None])[0] < 0.005
    far = checker.soft_clearance((tip + shift)[None])[0] > DEFAULT_ARM.soft.radius + 0.02
    if near:
        assert res.soft_hits[0] == 1 and not res.feasible[0]
    if far:
        assert res.soft_hits[0] == 0 and res.feasible[0]
    if shift @ shift == 0.0 or shift[2] == 0.06:
        assert near or far  # the examples decide
