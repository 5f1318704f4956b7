"""Pictures of a run, drawn from what the robot knows: tip-camera frames as PNG and the path
picture (top and side views of the reconstructed grid with the planned and executed tip
paths and the perceived target)."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array

PANEL = 360  # px, each of the two views


def png(rgb: Array) -> bytes:
    """(H, W, 3) uint8 RGB -> PNG bytes."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(np.asarray(rgb, np.uint8), cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def _panel(
    grid: OccupancyGrid,
    axes: tuple[int, int],
    paths: list[tuple[Array, tuple[int, int, int]]],
    target: Array | None,
    radius: float,
    title: str,
) -> NDArray[np.uint8]:
    """One orthographic view along the axis not in `axes`: occupied voxels shaded by depth."""
    a, b = axes
    depth_axis = 3 - a - b
    occ = grid.states == 2
    seen = occ.any(axis=depth_axis)
    # index of the voxel nearest the viewer: top view looks down z, side view along -y
    idx = np.argmax(occ if depth_axis != 2 else occ[:, :, ::-1], axis=depth_axis).astype(float)
    n = occ.shape[depth_axis]
    shade = 1.0 - idx / max(n - 1, 1) if depth_axis == 2 else idx / max(n - 1, 1)
    img2 = np.full(seen.shape, 245.0)
    img2[seen] = 60 + 120 * (1.0 - shade[seen])
    # side view: (x, z) with z up; top view: (x, y) with x up, y to the left
    img2 = img2.T[::-1] if depth_axis == 1 else img2[::-1, ::-1]
    h, w = img2.shape
    scale = PANEL / max(h, w)
    img = cv2.resize(
        img2.astype(np.uint8),
        (max(1, int(w * scale)), max(1, int(h * scale))),
        interpolation=cv2.INTER_NEAREST,
    )
    img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    origin, voxel = np.asarray(grid.origin, float), grid.voxel

    def px(p: Array) -> tuple[int, int]:
        c = (np.asarray(p, float) - origin) / voxel
        if depth_axis == 1:
            return int(c[0] * scale), int((h - c[2]) * scale)
        return int((w - c[1]) * scale), int((h - c[0]) * scale)

    for pts, colour in paths:
        if len(pts) >= 2:
            cv2.polylines(img, [np.array([px(p) for p in pts], np.int32)], False, colour, 2)
        for p in pts[-1:]:
            cv2.circle(img, px(p), 4, colour, -1)
    if target is not None:
        cv2.circle(img, px(target), max(3, int(radius / voxel * scale)), (0, 0, 220), 2)
    cv2.putText(img, title, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1)
    return np.asarray(img, dtype=np.uint8)


def path_picture(
    grid: OccupancyGrid,
    planned: Array,
    executed: Array | None,
    target: Array | None,
    radius: float = 0.0,
) -> bytes:
    """PNG: top (x up) and side (z up) views. `planned`, `executed` (N, 3) tip positions (m,
    world); blue planned, green executed (sensed), red circle the perceived target."""
    paths = [(np.asarray(planned, float).reshape(-1, 3), (200, 90, 30))]
    if executed is not None and len(executed):
        paths.append((np.asarray(executed, float).reshape(-1, 3), (40, 170, 40)))
    top = _panel(grid, (0, 1), paths, target, radius, "top (x up)")
    side = _panel(grid, (0, 2), paths, target, radius, "side (z up)")
    hh = max(top.shape[0], side.shape[0])
    pad = [
        cv2.copyMakeBorder(p, 0, hh - p.shape[0], 0, 4, cv2.BORDER_CONSTANT, value=(255,) * 3)
        for p in (top, side)
    ]
    ok, buf = cv2.imencode(".png", np.hstack(pad))
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()
