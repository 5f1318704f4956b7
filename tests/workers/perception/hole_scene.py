"""A ray-cast test scene: a red sphere on a shelf behind a board with a square hole, a wall
beyond, seen by the arm's camera from above the hole, so the hole's rim hides part of the
sphere in every view. Exact images, depths and surface points; world frame, metres."""

from __future__ import annotations

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud

from .synthetic import look_at

BOARD_X, WALL_X = 0.72, 1.0
HOLE_Y, HOLE_Z = (-0.06, 0.06), (0.24, 0.36)
CENTRE, RADIUS = np.array([0.80, 0.0, 0.15]), 0.035
WOOD, RED, GREY = (200, 170, 130), (200, 20, 20), (150, 150, 150)


def _in_hole(y: Array, z: Array) -> Array:
    return (y > HOLE_Y[0]) & (y < HOLE_Y[1]) & (z > HOLE_Z[0]) & (z < HOLE_Z[1])


def render(T: Array, with_board: bool = True) -> tuple[CameraView, np.ndarray]:
    """The view from camera pose T (its RGB image) and the sphere's exact mask (H, W);
    without the board when not `with_board`."""
    cam = DEFAULT_ARM.camera
    uu, vv = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    pix = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)])
    d = (T[:3, :3] @ (np.linalg.inv(cam.K) @ pix)).T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = T[:3, 3]
    t_board = (BOARD_X - o[0]) / d[:, 0]
    hit = o + t_board[:, None] * d
    board = (t_board > 0) & ~_in_hole(hit[:, 1], hit[:, 2]) & with_board
    w = CENTRE - o
    t = d @ w
    dist2 = w @ w - t * t
    sphere = (dist2 <= RADIUS**2) & (t > 0) & ~board
    rgb = np.empty((d.shape[0], 3), np.uint8)
    rgb[:] = GREY
    rgb[board] = WOOD
    rgb[sphere] = RED
    shape = (cam.height, cam.width)
    return CameraView(rgb.reshape(*shape, 3), T, cam.K, 0.0), sphere.reshape(shape)


def cloud(step: float = 0.004) -> PointCloud:
    """What a good reconstruction holds: the board's front face around the hole, the wall
    beyond, and the sphere's surface facing the cameras (x < centre)."""
    ys, zs = np.meshgrid(np.arange(-0.3, 0.3, step), np.arange(0.0, 0.45, step))
    ys, zs = ys.ravel(), zs.ravel()
    keep = ~_in_hole(ys, zs)
    board = np.c_[np.full(keep.sum(), BOARD_X), ys[keep], zs[keep]]
    wall = np.c_[np.full(ys.size, WALL_X), ys, zs]
    rng = np.random.default_rng(0)
    n = rng.normal(size=(3000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ball = CENTRE + RADIUS * n[n[:, 0] < 0]
    pts = np.concatenate([board, wall, ball])
    colours = np.concatenate(
        [
            np.tile(WOOD, (len(board), 1)),
            np.tile(GREY, (len(wall), 1)),
            np.tile(RED, (len(ball), 1)),
        ]
    ).astype(np.uint8)
    return PointCloud(pts, colours, np.ones(len(pts)))


def views() -> tuple[list[CameraView], list[np.ndarray]]:
    """Six views from above the hole looking at the sphere, and the sphere's masks in them."""
    out = [
        render(look_at(np.array([x, y, 0.48]), CENTRE))
        for x in (0.50, 0.56)
        for y in (-0.06, 0.0, 0.06)
    ]
    return [v for v, _ in out], [m for _, m in out]
