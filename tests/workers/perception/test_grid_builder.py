"""Cloud -> occupancy grid: occupied surfaces, free space carved along rays, the arm's body, and
batched lookups against a brute-force reference."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.grid_bench import mark_body_whole_array
from hyreach import DEFAULT_ARM
from hyreach.backbone import backbone_points
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from workers.perception.cloud import PointCloud
from workers.perception.grid_builder import GridSettings, build_grid, fill_holes, mark_body

from .synthetic import PLANE_POINT, camera_grid, plane_axes, render_plane, texture

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0, 0, 0, 0])


def plane_cloud(n: int = 20000, seed: int = 0) -> PointCloud:
    rng = np.random.default_rng(seed)
    e1, e2, _ = plane_axes()
    a, b = rng.uniform(-0.25, 0.25, (2, n))
    pts = PLANE_POINT + a[:, None] * e1 + b[:, None] * e2
    return PointCloud(pts, np.full((n, 3), 128, np.uint8), np.ones(n, np.float32))


def test_surfaces_free_space_and_unknown():
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid()]
    grid = build_grid(plane_cloud(), views, GridSettings(unseen_free=False))
    _, _, n = plane_axes()
    near = PLANE_POINT + np.stack(np.meshgrid(*[[-0.01, 0, 0.01]] * 3), -1).reshape(-1, 3)
    assert (grid.lookup(near) == OCCUPIED).any()  # the plane is a one-voxel sheet
    # between the cameras and the plane: free; behind the plane: never observed
    cam = views[5].T_world_cam[:3, 3]
    mid = cam + 0.5 * (PLANE_POINT - cam)
    assert grid.lookup(mid[None])[0] == FREE
    behind = PLANE_POINT - 0.08 * n
    assert grid.lookup(behind[None])[0] == UNKNOWN
    c = grid.counts()
    assert c["free"] > 1000 and c["occupied"] > 500


def test_an_empty_cloud_carves_nothing():
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid(2, 1)]
    grid = build_grid(PointCloud.empty(), views, GridSettings(unseen_free=False))
    assert grid.counts()["free"] == 0 and grid.counts()["occupied"] == 0


def test_only_what_no_camera_could_see_is_assumed_free():
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid(2, 1)]
    grid = build_grid(PointCloud.empty(), views, GridSettings(unseen_free=True))
    cam = views[0].T_world_cam
    ahead = cam[:3, 3] + 0.3 * cam[:3, 2]  # in view, nothing reconstructed: unknown
    behind = cam[:3, 3] - 0.3 * cam[:3, 2]  # no camera looks there: free
    assert grid.lookup(np.stack([ahead, behind])).tolist() == [UNKNOWN, FREE]


def test_unseen_space_above_and_ahead_of_the_views_stays_unknown():
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid(2, 1)]
    grid = build_grid(PointCloud.empty(), views, GridSettings(unseen_free=True))
    T = views[0].T_world_cam
    assert np.linalg.norm(T[:2, 2]) > 0.3  # the views look ahead, not straight down
    up, down = T[:3, :3] @ [0.0, -0.2, 0.2], T[:3, :3] @ [0.0, 0.2, 0.2]  # above / below the image
    above, below = T[:3, 3] + up, T[:3, 3] + down
    for p in (above, below):  # out of every view
        for v in views:
            c = v.T_world_cam[:3, :3].T @ (p - v.T_world_cam[:3, 3])
            row = v.K[1, 1] * c[1] / c[2] + v.K[1, 2]
            assert c[2] <= 0 or not 0 <= row < v.rgb.shape[0]
    # a board rising above the cameras' upper edge could be there; under the lower edge, beside
    # the camera, is the arm's own side of the scene
    assert grid.lookup(np.stack([above, below])).tolist() == [UNKNOWN, FREE]
    flat = build_grid(PointCloud.empty(), views, GridSettings(unseen_free=True, max_depth=0.1))
    assert flat.lookup(above[None])[0] == FREE  # beyond max_depth: not ahead of anything


def test_the_arm_body_is_free_space():
    grid = build_grid(PointCloud.empty(), [], GridSettings(), HOME[None], DEFAULT_ARM)
    bb = backbone_points(HOME, DEFAULT_ARM).points[0]
    inside = np.all((bb >= grid.origin) & (bb < grid.upper), axis=1)
    assert (grid.lookup(bb[inside]) == FREE).all()


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.floats(0.005, 0.05),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
)
def test_lookups_agree_with_brute_force(seed, voxel, origin):
    rng = np.random.default_rng(seed)
    shape = tuple(int(x) for x in rng.integers(1, 12, 3))
    states = rng.integers(0, 3, shape).astype(np.uint8)
    grid = OccupancyGrid(states, np.array(origin), voxel)
    pts = grid.origin + rng.uniform(-2, np.array(shape) + 2, (300, 3)) * voxel
    fast = grid.lookup(pts)
    for p, got in zip(pts, fast, strict=True):
        ijk = [int(np.floor((p[a] - grid.origin[a]) / voxel)) for a in range(3)]
        inside = all(0 <= ijk[a] < shape[a] for a in range(3))
        ref = states[ijk[0], ijk[1], ijk[2]] if inside else UNKNOWN
        assert got == ref
    blocked = grid.blocked(pts, "occupied")
    assert (blocked == (fast != FREE)).all()
    assert (grid.blocked(pts, "free") == (fast == OCCUPIED)).all()


def _brute_fill(depth: np.ndarray) -> np.ndarray:
    """Reference for `fill_holes`: flood each NaN region and take the least finite 8-neighbour."""
    out = depth.copy()
    h, w = depth.shape
    seen = np.zeros_like(depth, bool)
    for i in range(h):
        for j in range(w):
            if np.isfinite(depth[i, j]) or seen[i, j]:
                continue
            stack, region, border = [(i, j)], [], []
            seen[i, j] = True
            while stack:
                a, b = stack.pop()
                region.append((a, b))
                for da in (-1, 0, 1):
                    for db in (-1, 0, 1):
                        y, x = a + da, b + db
                        if not (0 <= y < h and 0 <= x < w):
                            continue
                        if np.isfinite(depth[y, x]):
                            border.append(depth[y, x])
                        elif abs(da) + abs(db) == 1 and not seen[y, x]:
                            seen[y, x] = True
                            stack.append((y, x))
            for a, b in region:
                out[a, b] = min(border) if border else np.nan
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.1, 0.9))
def test_depth_holes_are_filled_with_the_nearest_surface_around_them(seed, holes):
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.2, 1.0, (9, 11))
    depth[rng.random(depth.shape) < holes] = np.nan
    filled = fill_holes(depth)
    np.testing.assert_array_equal(filled, _brute_fill(depth))
    finite = np.isfinite(depth)
    np.testing.assert_array_equal(filled[finite], depth[finite])  # matched cells unchanged


def test_a_textureless_patch_is_carved_up_to_its_outline_not_through_it():
    """Points missing inside a disk of the plane (no stereo match there): with the fill, the
    space in front of the patch is free as in front of the rest of the plane; behind the plane
    stays unknown either way; without the fill the space in front of the patch stays unknown."""
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid()]
    cloud = plane_cloud(40000)
    _, _, n = plane_axes()
    keep = np.linalg.norm(cloud.points - PLANE_POINT, axis=1) > 0.06
    patchy = PointCloud(cloud.points[keep], cloud.colors[keep], cloud.confidence[keep])
    cam = views[5].T_world_cam[:3, 3]
    front = PLANE_POINT + 0.04 * (cam - PLANE_POINT) / np.linalg.norm(cam - PLANE_POINT)
    behind = PLANE_POINT - 0.08 * n
    filled = build_grid(patchy, views, GridSettings(unseen_free=False))
    bare = build_grid(patchy, views, GridSettings(unseen_free=False, fill_holes=False))
    assert filled.lookup(np.stack([front, behind])).tolist() == [FREE, UNKNOWN]
    assert bare.lookup(front[None])[0] == UNKNOWN


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 0.08))
def test_the_body_is_carved_as_the_whole_array_reference_carves_it(seed, margin):
    rng = np.random.default_rng(seed)
    visited = HOME + np.c_[rng.uniform(-0.6, 0.6, (3, 6)), rng.uniform(0, 60, (3, 3))]
    lower, upper = np.array([0.0, -0.5, 0.0]), np.array([1.0, 0.5, 0.8])
    grid = OccupancyGrid.empty(lower, upper, 0.02, UNKNOWN)
    grid.states[rng.random(grid.states.shape) < 0.2] = OCCUPIED
    ref = OccupancyGrid(grid.states.copy(), grid.origin, grid.voxel)
    mark_body(grid, visited, DEFAULT_ARM, margin)
    mark_body_whole_array(ref, visited, margin)  # the first form (bench.grid_bench)
    np.testing.assert_array_equal(grid.states, ref.states)
    assert (grid.states == FREE).any()  # the body lies partly inside this box
