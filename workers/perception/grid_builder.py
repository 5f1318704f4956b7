"""Point cloud + camera poses -> occupancy grid.

Voxels holding reconstructed points are OCCUPIED; voxels that camera rays passed through on their
way to a reconstructed surface are FREE; everything else stays UNKNOWN (the planner decides how
unknown counts). Space the arm's own body occupied at the configurations it visited is FREE too
(the robot was there).

A pixel with nothing reconstructed behind it is no evidence of free space by itself: a
texture-less surface gives no stereo match inside, only at its outline. So a hole in a view's
depth (a connected region of pixels with no point) carves only as deep as the nearest surface
around it (`fill_holes`): whatever fills the hole is bounded by matched edges, and the nearest
of them is the deepest the hole may be carved without passing through it. Without the fill, a
further view added unknown space: what its frustum covered without a match had been outside
every view (free under `unseen_free`) and became unknown; on the development split this kept
clutter goals unplannable after every look-again round.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit
from numpy.typing import NDArray

from hyreach.arm_description import ArmDescription
from hyreach.backbone import backbone_points
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.fusion import project


@dataclass(frozen=True)
class GridSettings:
    """`lower`/`upper` (3,) workspace box and `voxel` in metres; `cell` px of the z-buffer;
    `body_margin` m of free space around the arm's own body along its visited path. With
    `unseen_free`, space that no view's field of view (out to `max_depth` m) ever covered is
    free: the operator keeps the workspace outside the scene in front of the camera clear, as
    the home region; what the cameras could have seen but did not (occluded, behind surfaces,
    no stereo match) stays unknown, and so does unseen space above and ahead of a view (above
    its image's upper edge, within its horizontal field of view + `ahead_margin_deg`, out to
    `max_depth` m): a board that rises above the cameras' upper edge is scene, not clear
    workspace."""

    lower: tuple[float, float, float] = (-0.45, -0.65, -0.04)
    upper: tuple[float, float, float] = (1.2, 0.65, 1.0)
    voxel: float = 0.01
    cell: int = 3
    surface_margin: float = 0.02
    min_points: int = 1
    body_margin: float = 0.07
    body_steps: int = 6
    unseen_free: bool = True
    max_depth: float = 1.2
    ahead_margin_deg: float = 10.0
    fill_holes: bool = True


def zbuffer(view: CameraView, cloud: PointCloud, cell: int) -> Array:
    """Nearest reconstructed depth (h, w) m per `cell` x `cell` pixel block of a view, NaN where
    no point projects."""
    H, W = view.rgb.shape[:2]
    h, w = H // cell, W // cell
    u, v, z = project(view, cloud.points)
    ok = (z > 0) & (u >= 0) & (u < w * cell) & (v >= 0) & (v < h * cell)
    flat = (v[ok] // cell).astype(np.int64) * w + (u[ok] // cell).astype(np.int64)
    buf = np.full(h * w, np.inf)
    np.minimum.at(buf, flat, z[ok])
    buf[~np.isfinite(buf)] = np.nan
    return buf.reshape(h, w)


def fill_holes(depth: Array) -> Array:
    """The z-buffer `depth` (h, w) m with each hole (a 4-connected region of NaN cells) set to
    the smallest depth of the cells bordering it (8-neighbours); holes with no finite border
    (an empty view) stay NaN."""
    hole = ~np.isfinite(depth)
    if not hole.any() or hole.all():
        return depth
    n, labels = cv2.connectedComponents(hole.astype(np.uint8), connectivity=4)
    fill = np.full(n, np.inf)
    h, w = depth.shape
    padded_lab = np.pad(labels, 1)
    for dy, dx in itertools.product((-1, 0, 1), repeat=2):
        if dy == 0 and dx == 0:
            continue
        lab = padded_lab[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        border = ~hole & (lab > 0)  # a finite cell next to a hole cell
        np.minimum.at(fill, np.asarray(lab[border], np.intp), depth[border])
    fill[0] = np.nan  # label 0: the finite cells themselves
    fill[~np.isfinite(fill)] = np.nan
    return np.where(hole, fill[labels], depth)


@njit(cache=True)
def _march(
    states: NDArray[np.uint8],
    start: NDArray[np.float64],
    dirs: NDArray[np.float64],
    reach: NDArray[np.float64],
    step: float,
    origin: NDArray[np.float64],
    voxel: float,
) -> None:
    """Set FREE every non-occupied voxel that ray r passes through from `start` for `reach[r]`
    (in units of its direction vector's length), sampled every `step` of that length."""
    nx, ny, nz = states.shape
    for r in range(dirs.shape[0]):
        n = int(reach[r] / step)
        for k in range(1, n + 1):
            t = k * step
            i = int(np.floor((start[0] + dirs[r, 0] * t - origin[0]) / voxel))
            j = int(np.floor((start[1] + dirs[r, 1] * t - origin[1]) / voxel))
            m = int(np.floor((start[2] + dirs[r, 2] * t - origin[2]) / voxel))
            if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz and states[i, j, m] != 2:
                states[i, j, m] = 1


def carve_free(
    grid: OccupancyGrid, view: CameraView, depth: Array, cell: int, margin: float
) -> None:
    """Mark FREE the voxels along each z-buffer cell's central ray from the camera to
    `margin` m short of the surface it met (in place; occupied voxels are left alone)."""
    h, w = depth.shape
    uu, vv = np.meshgrid((np.arange(w) + 0.5) * cell, (np.arange(h) + 0.5) * cell)
    ok = np.isfinite(depth)
    if not ok.any():
        return
    pix = np.stack([uu[ok], vv[ok], np.ones(ok.sum())])
    rays = (view.T_world_cam[:3, :3] @ (np.linalg.inv(view.K) @ pix)).T  # z-component 1 in cam
    reach = np.maximum(depth[ok] - margin, 0.0)
    step = grid.voxel * 0.7 / float(np.max(np.linalg.norm(rays, axis=1)))
    _march(
        grid.states,
        np.ascontiguousarray(view.T_world_cam[:3, 3], dtype=np.float64),
        np.ascontiguousarray(rays, dtype=np.float64),
        np.ascontiguousarray(reach, dtype=np.float64),
        step,
        np.asarray(grid.origin, dtype=np.float64),
        float(grid.voxel),
    )


def mark_body(grid: OccupancyGrid, visited: Array, arm: ArmDescription, margin: float) -> None:
    """Mark FREE the voxels within each backbone point's link radius + `margin` m at every
    visited configuration (M, 9) (in place; never over OCCUPIED)."""
    if len(visited) == 0:
        return
    bb = backbone_points(np.asarray(visited, float), arm)
    v = grid.voxel
    for r in np.unique(bb.radii):
        pts = bb.points[:, bb.radii == r].reshape(-1, 3)
        reach = r + margin
        k = int(np.ceil(reach / v))
        off = np.stack(np.meshgrid(*[np.arange(-k, k + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
        off = off[np.linalg.norm(off * v, axis=1) <= reach]
        base = np.floor((pts - grid.origin) / v).astype(np.int64)
        _free_balls(grid.states, np.unique(base, axis=0), np.ascontiguousarray(off, np.int64))


@njit(cache=True)
def _free_balls(
    states: NDArray[np.uint8], centres: NDArray[np.int64], offsets: NDArray[np.int64]
) -> None:
    """Set FREE every non-occupied voxel at centres[c] + offsets[o] (voxel indices, (C, 3) and
    (O, 3)) that lies in the grid."""
    nx, ny, nz = states.shape
    for c in range(centres.shape[0]):
        for o in range(offsets.shape[0]):
            i = centres[c, 0] + offsets[o, 0]
            j = centres[c, 1] + offsets[o, 1]
            m = centres[c, 2] + offsets[o, 2]
            if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz and states[i, j, m] != 2:
                states[i, j, m] = 1


def swept(visited: Array, steps: int) -> Array:
    """The visited configurations (M, 9) and `steps` joint-space points between each
    consecutive two: the arm moved through them on its way from view to view."""
    if len(visited) < 2:
        return visited
    f = np.linspace(0.0, 1.0, steps + 1)[:-1, None]
    legs = [a + f * (b - a) for a, b in itertools.pairwise(visited)]
    return np.concatenate([*legs, visited[-1:]])


@njit(cache=True)
def _unseen_to_free(
    states: NDArray[np.uint8],
    origin: NDArray[np.float64],
    voxel: float,
    R_cam_world: NDArray[np.float64],
    t_cam_world: NDArray[np.float64],
    K: NDArray[np.float64],
    size: NDArray[np.float64],
    max_depth: float,
    centre: NDArray[np.float64],
    heading: NDArray[np.float64],
    cos_ahead: NDArray[np.float64],
) -> None:
    """Set FREE every UNKNOWN voxel whose centre lies in no view's frustum (V views: world ->
    camera rotations (V, 3, 3) and translations (V, 3), intrinsics (V, 3, 3), image sizes
    (V, 2) px) between 1 cm and `max_depth` m, and above-ahead of none: above the plane of the
    view's upper image edge, within `max_depth` m horizontally of its camera centre (V, 3), at
    a bearing whose cosine to the view's horizontal heading (V, 2) unit is at least
    `cos_ahead` (V,) (above 1 for views looking straight down: none)."""
    nx, ny, nz = states.shape
    for i in range(nx):
        x = origin[0] + (i + 0.5) * voxel
        for j in range(ny):
            y = origin[1] + (j + 0.5) * voxel
            for k in range(nz):
                if states[i, j, k] != 0:
                    continue
                z = origin[2] + (k + 0.5) * voxel
                seen = False
                above_ahead = False
                for v in range(R_cam_world.shape[0]):
                    R, t = R_cam_world[v], t_cam_world[v]
                    cz = R[2, 0] * x + R[2, 1] * y + R[2, 2] * z + t[2]
                    cy = R[1, 0] * x + R[1, 1] * y + R[1, 2] * z + t[1]
                    if 0.01 <= cz <= max_depth:
                        cx = R[0, 0] * x + R[0, 1] * y + R[0, 2] * z + t[0]
                        u = K[v, 0, 0] * cx / cz + K[v, 0, 2]
                        w = K[v, 1, 1] * cy / cz + K[v, 1, 2]
                        if 0.0 <= u < size[v, 0] and 0.0 <= w < size[v, 1]:
                            seen = True
                            break
                    if above_ahead or cy * K[v, 1, 1] + K[v, 1, 2] * cz >= 0.0:
                        continue  # below the upper edge's plane (pixel row v >= 0)
                    dx, dy = x - centre[v, 0], y - centre[v, 1]
                    r = np.sqrt(dx * dx + dy * dy)
                    if 1e-6 < r <= max_depth and dx * heading[v, 0] + dy * heading[v, 1] >= (
                        cos_ahead[v] * r
                    ):
                        above_ahead = True
                if not seen and not above_ahead:
                    states[i, j, k] = 1


def free_unseen(
    grid: OccupancyGrid, views: list[CameraView], max_depth: float, ahead_margin_deg: float = 10.0
) -> None:
    """Mark FREE the unknown voxels outside every view's field of view and not above-ahead of
    any view (in place; see `GridSettings`)."""
    if not views:
        grid.states[grid.states == UNKNOWN] = FREE
        return
    # C order whatever the number of views: one compiled specialisation of the kernel
    R = np.ascontiguousarray(np.stack([v.T_world_cam[:3, :3].T for v in views]), np.float64)
    t = np.stack([-v.T_world_cam[:3, :3].T @ v.T_world_cam[:3, 3] for v in views])
    K = np.stack([v.K for v in views]).astype(np.float64)
    size = np.array([[v.rgb.shape[1], v.rgb.shape[0]] for v in views], dtype=np.float64)
    centre = np.stack([v.T_world_cam[:3, 3] for v in views]).astype(np.float64)
    fwd = np.stack([v.T_world_cam[:2, 2] for v in views]).astype(np.float64)
    norm = np.linalg.norm(fwd, axis=1, keepdims=True)
    heading = np.where(norm > 0.3, fwd / np.maximum(norm, 1e-9), 0.0)
    half = np.arctan(size[:, 0] / (2.0 * K[:, 0, 0])) + np.radians(ahead_margin_deg)
    cos_ahead = np.where(norm[:, 0] > 0.3, np.cos(np.minimum(half, np.pi)), 2.0)
    _unseen_to_free(
        grid.states,
        np.asarray(grid.origin, np.float64),
        float(grid.voxel),
        R,
        t,
        K,
        size,
        float(max_depth),
        centre,
        np.ascontiguousarray(heading),
        np.ascontiguousarray(cos_ahead),
    )


def build_grid(
    cloud: PointCloud,
    views: list[CameraView],
    settings: GridSettings | None = None,
    visited: Array | None = None,
    arm: ArmDescription | None = None,
) -> OccupancyGrid:
    """The occupancy grid of a reconstruction: occupied where at least `min_points` cloud points
    fall, free along the views' rays up to the surfaces they met, and free within `body_margin`
    of the arm's body at the `visited` configurations (M, 9), in visiting order, and on its way
    between them, when given with the `arm`; and, with `unseen_free`, free outside every view's
    field of view."""
    s = settings or GridSettings()
    grid = OccupancyGrid.empty(np.array(s.lower), np.array(s.upper), s.voxel, UNKNOWN)
    shape = np.array(grid.states.shape)
    if len(cloud):
        idx = np.floor((cloud.points - grid.origin) / s.voxel).astype(np.int64)
        idx = idx[np.all((idx >= 0) & (idx < shape), axis=1)]
        flat = np.ravel_multi_index(tuple(idx.T), tuple(shape))
        counts = np.bincount(flat, minlength=int(np.prod(shape)))
        grid.states.reshape(-1)[counts >= s.min_points] = OCCUPIED
    for view in views:
        depth = zbuffer(view, cloud, s.cell)
        if s.fill_holes:
            depth = fill_holes(depth)
        carve_free(grid, view, depth, s.cell, s.surface_margin)
    if visited is not None and arm is not None and len(visited):
        mark_body(grid, swept(np.asarray(visited, float), s.body_steps), arm, s.body_margin)
    if s.unseen_free:
        free_unseen(grid, views, s.max_depth, s.ahead_margin_deg)
    return grid
