"""Posture seeds: the soft base placement is exact CC geometry (property), and the seeds put
the model tip on the goal with the wrist in free space."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from hyreach.cc_model import cc_transform
from hyreach.scene.schema import Box
from sim_backend.ground_truth_grid import voxelise
from workers.planning.planner import make_checker, planning_bounds
from workers.planning.postures import BEHIND, WRIST_NEED, arc_points, base_placements, posture_seeds
from workers.planning.problem import HOME, PlannerSettings

TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))


@settings(max_examples=60, deadline=None)
@given(
    a=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1),
    theta=st.floats(0.0, 2.4),
    psi=st.floats(0.0, 6.3),
)
def test_the_arc_from_a_placement_ends_at_the_goal_along_its_tangent(a, theta, psi):
    p = np.array([0.6, 0.1, 0.2])
    a = np.asarray(a) / np.linalg.norm(a)
    L = DEFAULT_ARM.soft.length
    base, t_b, w = base_placements(p, a, np.array([theta]), np.array([psi]), L)
    assert abs(np.linalg.norm(t_b[0]) - 1) < 1e-9 and abs(w[0] @ t_b[0]) < 1e-9
    # the CC arc in a base frame (x towards w, z along t_b), bent by theta towards x
    R = np.stack([w[0], np.cross(t_b[0], w[0]), t_b[0]], axis=1)
    T = cc_transform(np.array(theta / L), np.array(0.0), np.array(L))
    assert np.allclose(base[0] + R @ T[:3, 3], p, atol=1e-9)
    assert np.allclose(R @ T[:3, 2], a, atol=1e-9)
    pts = arc_points(base, t_b, w, np.array([theta]), L, 5)
    assert np.allclose(pts[0, -1], p, atol=1e-9)


def test_seeds_put_the_tip_on_the_goal_with_the_wrist_clear():
    grid = voxelise([TABLE])
    s = PlannerSettings()
    checker = make_checker(grid, DEFAULT_ARM, s)
    start = np.asarray(HOME, float)
    lower, upper = planning_bounds(DEFAULT_ARM, start, s)
    p, a = np.array([0.65, 0.05, 0.12]), np.array([0.6, 0.0, -0.8])
    seeds = posture_seeds(
        DEFAULT_ARM, p, a, 12, lower, upper, checker, np.random.default_rng(0), start
    )
    assert len(seeds) >= 4  # of 12 asked: the rigid IK from random seeds converges for some
    assert np.all(seeds >= lower - 1e-9) and np.all(seeds <= upper + 1e-9)
    T = tip_pose(seeds, DEFAULT_ARM)
    err = np.linalg.norm(T[:, :3, 3] - p, axis=1)
    ang = np.arccos(np.clip(T[:, :3, 2] @ a, -1, 1))
    assert np.median(err) < 0.01 and np.median(ang) < 0.1  # seeds, before any refinement
    # the wrist behind each seed's soft base is where the placement put it: in free space
    T_base = tip_pose(np.c_[seeds[:, :6], np.zeros((len(seeds), 3))], DEFAULT_ARM)
    base = T_base[:, :3, 3] - T_base[:, :3, 2] * DEFAULT_ARM.soft.length
    behind = base[:, None] - T_base[:, None, :3, 2] * np.asarray(BEHIND)[None, :, None]
    assert checker.rigid_clearance(behind.reshape(-1, 3)).min() >= WRIST_NEED - 0.01


def test_no_seed_when_no_placement_is_free():
    grid = voxelise([Box(name="block", position=(0.6, 0.0, 0.2), size=(0.8, 0.8, 0.8))])
    s = PlannerSettings()
    checker = make_checker(grid, DEFAULT_ARM, s)
    lower, upper = planning_bounds(DEFAULT_ARM, np.asarray(HOME, float), s)
    seeds = posture_seeds(
        DEFAULT_ARM,
        np.array([0.6, 0.0, 0.2]),
        np.array([1.0, 0.0, 0.0]),
        8,
        lower,
        upper,
        checker,
        np.random.default_rng(0),
    )
    assert seeds.shape == (0, 9)
