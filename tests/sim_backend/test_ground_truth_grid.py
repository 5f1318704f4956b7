"""The ground-truth grid agrees with the simulator's own geometry."""

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from hyreach.occupancy import OCCUPIED
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.pybullet.world import build_world
from sim_backend.scenes import instantiate, load_scene


def test_grid_matches_pybullet_distances(tmp_path):
    inst = instantiate(load_scene("clutter"), seed=4)
    grid = ground_truth_grid(inst, voxel=0.01)
    pb = BulletClient(pybullet.DIRECT)
    try:
        bodies = build_world(pb, inst.obstacles, {g.name: g.shape for g in inst.goals}, tmp_path, 4)
        probe = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=1e-4))
        rng = np.random.default_rng(0)
        idx = np.stack([rng.integers(0, n, 1500) for n in grid.shape], -1)
        # oversample voxels near things: every occupied voxel's neighbours
        occ = np.argwhere(grid.states == OCCUPIED)
        idx = np.concatenate(
            [idx, occ[rng.integers(0, len(occ), 1500)] + rng.integers(-2, 3, (1500, 3))]
        )
        idx = np.clip(idx, 0, np.asarray(grid.shape) - 1)
        agree = 0
        for i in idx:
            c = grid.centers(i)
            pb.resetBasePositionAndOrientation(probe, c.tolist(), [0, 0, 0, 1])
            near = any(pb.getClosestPoints(probe, b, 0.005 - 1e-4) for b in bodies.names)
            occupied = grid.states[tuple(i)] == OCCUPIED
            agree += int(near == occupied)
        assert agree / len(idx) > 0.97  # mismatches only where a surface grazes the half-voxel
    finally:
        pb.disconnect()


def test_goal_centres_are_occupied_and_the_air_above_the_table_is_free():
    inst = instantiate(load_scene("open"), seed=0)
    grid = ground_truth_grid(inst)
    for centre in inst.goal_positions().values():
        assert grid.lookup(centre) == OCCUPIED
    assert grid.lookup(np.array([0.55, 0.0, 0.35])) != OCCUPIED  # the home tip
    assert grid.lookup(np.array([0.5, 0.0, -0.02])) == OCCUPIED  # the table
    no_goals = ground_truth_grid(inst, include_goals=False)
    assert all(no_goals.lookup(c) != OCCUPIED for c in inst.goal_positions().values())
