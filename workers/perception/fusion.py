"""Fusing per-view depth maps into one point cloud with consistency checks.

A view's depth is kept where its stereo pairs agree, then only where other views' depth maps
confirm it (geometric consistency: the point projected into view k lands within a relative
tolerance of view k's own depth there). Confidence grows with the number of confirming views.

Semi-global matching fattens foreground: pixels just past an object's outline, which see the
background, get the object's depth (the matching window straddles the outline, and smoothing
carries the disparity into a weakly textured background). Every view sees such a fringe from
about the same side, so the views confirm one another's. `fuse_views` drops each view's
`fattened_fringe`: grown from the near side of its depth jumps up to the nearest image edge, the
object's true outline (docs/PERCEPTION.md).
"""

from __future__ import annotations

import cv2
import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.stereo import PairDepth


def fuse_pairs(
    shape: tuple[int, int], pairs: list[PairDepth], rel_tol: float = 0.02
) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """One view's depth (H, W) m from its pair depths: per pixel the mean of the largest set of
    pair depths within `rel_tol` of their median, and how many pairs agreed (0 = no depth)."""
    if not pairs:
        return np.full(shape, np.nan, np.float32), np.zeros(shape, np.int32)
    stack = np.stack([p.depth for p in pairs])  # (P, H, W)
    ordered = np.sort(stack, axis=0)  # NaNs last
    valid = np.isfinite(stack).sum(axis=0)
    med = np.take_along_axis(ordered, (np.maximum(valid, 1) - 1)[None] // 2, axis=0)[0]
    agree = np.abs(stack - med) <= rel_tol * med
    n = agree.sum(axis=0).astype(np.int32)
    mean = np.where(
        n > 0, np.nansum(np.where(agree, stack, 0.0), axis=0) / np.maximum(n, 1), np.nan
    )
    return mean.astype(np.float32), n


def _dense(m: NDArray[np.floating]) -> Array:
    """`m` as a C-contiguous float64 array: numpy multiplies (N, 3) by a strided 3 x 3 (a
    slice of a 4 x 4 pose, a transpose) without BLAS, 5-20 times slower."""
    return np.ascontiguousarray(m, dtype=np.float64)


def backproject(view: CameraView, depth: Array) -> Array:
    """World points (H, W, 3) m of a depth map (H, W) along the view's optical axis."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ _dense(np.linalg.inv(view.K).T)
    cam = rays * depth[..., None]
    return cam @ _dense(view.T_world_cam[:3, :3].T) + view.T_world_cam[:3, 3]


def project(view: CameraView, points: Array) -> tuple[Array, Array, Array]:
    """Pixel columns, rows and depths (N,) of world points (N, 3) in a view."""
    cam = (points - view.T_world_cam[:3, 3]) @ _dense(view.T_world_cam[:3, :3])
    z = np.ascontiguousarray(cam[:, 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = cam @ _dense(view.K.T)
        return uv[:, 0] / z, uv[:, 1] / z, z


def pixels(
    view: CameraView, points: Array, shape: tuple[int, int]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], Array]:
    """Of world points (N, 3): the indices (M,) of those projecting in front of the camera into
    an image of `shape` (H, W) (to the nearest pixel), their pixel rows and columns (M,) and
    depths (M,) m."""
    u, v, z = project(view, points)
    H, W = shape
    ui, vi = np.round(u), np.round(v)
    idx = np.flatnonzero((z > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)).astype(np.int64)
    return idx, vi[idx].astype(np.int64), ui[idx].astype(np.int64), z[idx]


def consistent_views(
    views: list[CameraView],
    depths: list[NDArray[np.float32]],
    i: int,
    points: Array,
    rel_tol: float = 0.015,
    neighbours: int = 6,
) -> NDArray[np.int32]:
    """For world points (N, 3) from view i: how many of the `neighbours` nearest other views'
    depth maps confirm them."""
    count = np.zeros(len(points), np.int32)
    centres = np.array([v.T_world_cam[:3, 3] for v in views])
    near = np.argsort(np.linalg.norm(centres - centres[i], axis=1))[1 : neighbours + 1]
    for k in near:
        idx, rows, cols, z = pixels(views[k], points, depths[k].shape)
        count[idx] += (np.abs(depths[k][rows, cols] - z) <= rel_tol * z).astype(np.int32)
    return count


def foreground_edges(depth: NDArray[np.float32], radius: int, jump: float) -> NDArray[np.bool_]:
    """Pixels (H, W) of a depth map (H, W) m with some depth more than `jump` (relative) farther
    within `radius` px (a square window): the foreground side of a depth edge, where matching
    fattens. NaN pixels are neither edges nor farther."""
    if radius <= 0:
        return np.zeros(depth.shape, dtype=bool)
    near = np.nan_to_num(depth, nan=0.0).astype(np.float32)
    far = cv2.dilate(near, np.ones((2 * radius + 1, 2 * radius + 1), np.uint8))
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (far > depth * (1.0 + jump))


def fattened_fringe(
    depth: NDArray[np.float32],
    rgb: Array,
    radius: int,
    jump: float,
    edge_gradient: float,
) -> NDArray[np.bool_]:
    """The pixels (H, W) that matching likely fattened in a view's depth (H, W) m: grown from
    the near side of each depth jump (`foreground_edges` at 1 px) into nearer pixels, at most
    `radius` px, through pixels of weak image gradient only (below `edge_gradient` grey
    levels per pixel in the view's RGB (H, W, 3)). A foreground bleeds into a weakly textured
    background as far as the matching window's smoothing carries it, and stops at the
    object's true outline, which is an image edge; against a textured background it hardly
    bleeds, and the growth stops at once."""
    if radius <= 0:
        return np.zeros(depth.shape, dtype=bool)
    zone = foreground_edges(depth, radius, jump)
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3) / 8.0  # grey levels per pixel
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    weak = zone & (np.hypot(gx, gy) < edge_gradient)
    fringe = (foreground_edges(depth, 1, jump) & weak).astype(np.uint8)
    kernel = np.ones((3, 3), np.uint8)
    for _ in range(radius - 1):
        grown = cv2.dilate(fringe, kernel) & weak
        if np.array_equal(grown, fringe):
            break
        fringe = grown.astype(np.uint8)
    return fringe.astype(bool)


def fuse_views(
    views: list[CameraView],
    depths: list[NDArray[np.float32]],
    agreement: list[NDArray[np.int32]],
    min_consistent: int = 2,
    rel_tol: float = 0.015,
    edge_radius: int = 0,
    edge_jump: float = 0.05,
    edge_gradient: float = 6.0,
) -> PointCloud:
    """The fused cloud: every view's depth pixels that at least `min_consistent` other views
    confirm and that lie outside its `fattened_fringe(depth, rgb, edge_radius, edge_jump,
    edge_gradient)`, coloured from their view, with confidence = confirmations / 4 (capped at
    1) scaled down for pixels only one stereo pair produced."""
    clouds: list[PointCloud] = []
    for i, (view, depth) in enumerate(zip(views, depths, strict=True)):
        fringe = fattened_fringe(depth, view.rgb, edge_radius, edge_jump, edge_gradient)
        ok = np.isfinite(depth) & ~fringe
        if not ok.any():
            continue
        pts = backproject(view, np.nan_to_num(depth))[ok]
        n = consistent_views(views, depths, i, pts, rel_tol)
        keep = n >= min_consistent
        conf = np.minimum(1.0, n[keep] / 4.0) * np.where(agreement[i][ok][keep] > 1, 1.0, 0.7)
        clouds.append(PointCloud(pts[keep], view.rgb[ok][keep], conf.astype(np.float32)))
    return PointCloud.concatenate(clouds)


def clean(
    cloud: PointCloud, voxel: float = 0.003, neighbours: int = 16, std: float = 2.0
) -> PointCloud:
    """Merge points within `voxel` m (confidence-weighted positions, summed confidence capped at
    1) and drop statistical outliers (open3d): points whose mean distance to their
    `neighbours` nearest is more than `std` standard deviations above the cloud's."""
    if len(cloud) == 0:
        return cloud
    key = np.floor(cloud.points / voxel).astype(np.int64)
    key -= key.min(axis=0)
    span = key.max(axis=0) + 1
    flat = (key[:, 0] * span[1] + key[:, 1]) * span[2] + key[:, 2]
    _, inv, cnt = np.unique(flat, return_inverse=True, return_counts=True)
    w = cloud.confidence.astype(float) + 1e-6
    m = len(cnt)
    pts = np.zeros((m, 3))
    np.add.at(pts, inv, cloud.points * w[:, None])
    wsum = np.bincount(inv, weights=w, minlength=m)
    pts /= wsum[:, None]
    col = np.zeros((m, 3))
    np.add.at(col, inv, cloud.colors.astype(float) * w[:, None])
    col /= wsum[:, None]
    conf = np.minimum(1.0, wsum)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    _, kept = pc.remove_statistical_outlier(nb_neighbors=neighbours, std_ratio=std)
    idx = np.asarray(kept, dtype=np.int64)
    return PointCloud(
        pts[idx], np.clip(col[idx], 0, 255).astype(np.uint8), conf[idx].astype(np.float32)
    )
