"""The FCL re-check: its octree is the grid's blocked voxels, and it agrees with the compiled
checker on random configurations (rigid hits, self-collision) within the checker's margin."""

import fcl
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from workers.planning.checker import FeasibilityChecker
from workers.planning.fcl_check import FclChecker, _octree
from workers.planning.problem import HOME


def _random_configs(n, seed, spread=0.8):
    rng = np.random.default_rng(seed)
    u = np.asarray(HOME) + np.c_[rng.uniform(-spread, spread, (n, 6)), np.zeros((n, 3))]
    u[:, 6:] = rng.uniform(0, 100, (n, 3))
    return u


def _small_grid() -> OccupancyGrid:
    """A 2 cm grid around the arm: a table under it and two blocks in front."""
    grid = OccupancyGrid.empty([-0.8, -0.8, -0.06], [1.0, 0.8, 1.1], 0.02, fill=FREE)
    grid.states[:, :, :3] = OCCUPIED  # the table, its top at z = 0
    idx = lambda p: grid.index(np.asarray(p, float))[0]  # noqa: E731
    for lo, hi in (((0.3, -0.3, 0.2), (0.5, -0.1, 0.5)), ((0.1, 0.1, 0.6), (0.3, 0.3, 0.7))):
        a, b = idx(lo), idx(hi)
        grid.states[a[0] : b[0], a[1] : b[1], a[2] : b[2]] = OCCUPIED
    return grid


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.005, 0.03))
def test_the_octree_holds_exactly_the_blocked_voxels(seed, voxel):
    """Spheres against the FCL octree agree with the exact sphere-box test on every voxel
    (random voxels plus a whole block, which the tree stores as one pruned leaf)."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1, 1, 3)
    grid = OccupancyGrid.empty(lo, lo + rng.uniform(0.1, 0.4, 3), voxel, fill=FREE)
    blocked = rng.random(grid.shape) < 0.05
    n = min(grid.shape) // 2
    blocked[:n, :n, :n] = True
    tree = _octree(grid, blocked)
    centres = grid.centers(np.argwhere(blocked))
    box_lo, box_hi = centres - voxel / 2, centres + voxel / 2
    for _ in range(200):
        p = rng.uniform(grid.origin - 0.03, grid.upper + 0.03)
        r = float(rng.uniform(1e-4, 0.03))
        d = np.linalg.norm(np.maximum(np.maximum(box_lo - p, 0), p - box_hi), axis=1).min()
        if abs(d - r) < 1e-6:
            continue
        ball = fcl.CollisionObject(fcl.Sphere(r), fcl.Transform(p))
        hit = fcl.collide(ball, tree, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
        assert hit == (d < r)


def test_fcl_agrees_with_the_checker_on_random_configurations():
    """Rigid hits: whatever FCL finds on the links as they are, the checker finds (it is
    conservative), and whatever the checker finds, FCL finds on the links grown by the
    checker's margin bound (half a sample spacing, four half voxel diagonals for its sphere
    need and its field's underestimate, 1 mm for rounding). Self-collision verdicts agree."""
    grid = _small_grid()
    checker = FeasibilityChecker(grid, DEFAULT_ARM, tau=6)
    u = _random_configs(300, 5)
    ours = checker.check(u)
    hd = grid.voxel * np.sqrt(3) / 2
    band = 0.02 / 2 + 4 * hd + 0.001
    exact = FclChecker.from_checker(checker).check(u)
    grown = FclChecker.from_checker(checker, inflate=band).check(u)
    fcl_hit, our_hit, grown_hit = exact.rigid_hits > 0, ours.rigid_hits > 0, grown.rigid_hits > 0
    assert fcl_hit.sum() > 0 and our_hit.sum() < len(u)  # both kinds occur
    assert not (fcl_hit & ~our_hit).any()  # zero for the checker -> zero for FCL
    assert not (our_hit & ~grown_hit).any()  # nonzero for the checker -> FCL within the band
    np.testing.assert_array_equal(exact.self_collides, ours.self_collides)
    assert ours.self_collides.any()
    # soft contacts: counted on the same samples, the same within a sample or two
    assert np.abs(exact.soft_hits - ours.soft_hits).max() <= 2
    # every configuration the checker passes has links FCL finds clear and no self-collision
    ok = ours.feasible
    assert ok.any() and (exact.rigid_hits[ok] == 0).all() and not exact.self_collides[ok].any()


def test_fcl_uses_the_checkers_unknown_policies_and_carving():
    """Unknown voxels block the rigid links (and the soft segment only when asked); a carved
    ball lets the soft segment touch; the outside of the grid blocks the rigid links."""
    u = np.asarray(HOME, float)[None]
    grid = OccupancyGrid.empty([-0.8, -0.8, -0.06], [1.0, 0.8, 1.1], 0.02, fill=FREE)
    fcl_free = FclChecker(grid, DEFAULT_ARM, tau=0)
    assert fcl_free.check(u).feasible[0]
    from hyreach.backbone import backbone_points

    bb = backbone_points(u, DEFAULT_ARM)
    tip = bb.points[0, -1]
    i = grid.index(tip)[0]
    grid.states[i[0] - 1 : i[0] + 2, i[1] - 1 : i[1] + 2, i[2] - 1 : i[2] + 2] = UNKNOWN
    assert FclChecker(grid, DEFAULT_ARM, tau=0, soft_unknown="free").check(u).feasible[0]
    strict = FclChecker(grid, DEFAULT_ARM, tau=0, soft_unknown="occupied").check(u)
    assert strict.soft_hits[0] > 0 and not strict.feasible[0]
    grid.states[grid.states == UNKNOWN] = OCCUPIED
    hit = FclChecker(grid, DEFAULT_ARM, tau=0).check(u)
    assert hit.soft_inside[0] > 0 and not hit.feasible[0]
    carved = FclChecker(grid, DEFAULT_ARM, tau=0, carve=[(tip, 0.04)]).check(u)
    assert carved.feasible[0] and carved.rigid_hits[0] == 0
    small = OccupancyGrid.empty([0.0, -0.8, -0.06], [1.0, 0.8, 1.1], 0.02, fill=FREE)
    assert FclChecker(small, DEFAULT_ARM).check(u).rigid_hits[0] > 0  # links beyond x = 0
    assert FclChecker(small, DEFAULT_ARM, unknown="free").check(u).rigid_hits[0] == 0
