"""A synthetic scene with known geometry: a randomly textured plane seen by a grid of cameras,
rendered exactly by a homography (no simulator); and camera and detection helpers."""

from __future__ import annotations

import cv2
import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.detection.detector import Detection2D

PLANE_POINT = np.array([0.6, 0.0, 0.2])


def plane_axes(tilt: float = 0.35) -> tuple[Array, Array, Array]:
    """In-plane axes e1, e2 and normal n of the plane, tilted `tilt` rad about world z."""
    n = np.array([-np.cos(tilt), -np.sin(tilt), 0.0])
    e1 = np.array([-np.sin(tilt), np.cos(tilt), 0.0])
    e2 = np.array([0.0, 0.0, 1.0])
    return e1, e2, n


def texture(size: int = 512, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.zeros((size, size, 3), np.float32)
    for sigma in (1.5, 4.0, 12.0):
        noise = rng.normal(0, 1, (size, size, 3)).astype(np.float32)
        img += cv2.GaussianBlur(noise, (0, 0), sigma) * sigma
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255).astype(np.uint8)


def camera_grid(cols: int = 4, rows: int = 3, spacing: float = 0.055) -> list[Array]:
    """Camera poses (4, 4), OpenCV axes, around (0.2, 0, 0.25) looking at the plane point."""
    poses = []
    for r in range(rows):
        for c in range(cols):
            p = np.array(
                [0.2, (c - (cols - 1) / 2) * spacing, 0.25 + (r - (rows - 1) / 2) * spacing]
            )
            z = PLANE_POINT - p
            z /= np.linalg.norm(z)
            x = np.cross(z, [0.0, 0.0, 1.0])
            x /= np.linalg.norm(x)
            y = np.cross(z, x)
            T = np.eye(4)
            T[:3, :3] = np.stack([x, y, z], axis=1)
            T[:3, 3] = p
            poses.append(T)
    return poses


def render_plane(T_world_cam: Array, tex: np.ndarray, extent: float = 1.0) -> CameraView:
    """The view of the textured plane (extent x extent m, centred on PLANE_POINT)."""
    cam = DEFAULT_ARM.camera
    e1, e2, _ = plane_axes()
    R, c = T_world_cam[:3, :3], T_world_cam[:3, 3]
    s = extent / tex.shape[0]
    A = np.array([[s, 0, -extent / 2], [0, s, -extent / 2], [0, 0, 1.0]])
    H = cam.K @ R.T @ np.stack([e1, e2, PLANE_POINT - c], axis=1) @ A
    rgb = cv2.warpPerspective(tex, H, (cam.width, cam.height), flags=cv2.INTER_LINEAR)
    return CameraView(rgb=rgb, T_world_cam=T_world_cam, K=cam.K, stamp=0.0)


BOARD_OFFSET = 0.1  # m: the board's plane lies this much nearer the cameras than the plane's
BOARD_SIZE = (0.14, 0.10)  # m along e1, e2, centred in front of PLANE_POINT


def _plane_homography(T_world_cam: Array, point: Array, extent: float, size: int) -> Array:
    """Texture pixels (size x size over extent x extent m, centred on `point`, in the plane's
    axes) -> image pixels of the camera at T_world_cam."""
    cam = DEFAULT_ARM.camera
    e1, e2, _ = plane_axes()
    R, c = T_world_cam[:3, :3], T_world_cam[:3, 3]
    s = extent / size
    A = np.array([[s, 0, -extent / 2], [0, s, -extent / 2], [0, 0, 1.0]])
    return cam.K @ R.T @ np.stack([e1, e2, point - c], axis=1) @ A


def render_board(T_world_cam: Array, tex: np.ndarray, board_tex: np.ndarray) -> CameraView:
    """The textured plane with a textured board (`BOARD_SIZE`, parallel to it, `BOARD_OFFSET`
    nearer) in front of it: a depth edge all round the board's outline."""
    cam = DEFAULT_ARM.camera
    back = render_plane(T_world_cam, tex).rgb
    _, _, n = plane_axes()
    w, h = BOARD_SIZE
    H = _plane_homography(T_world_cam, PLANE_POINT + n * BOARD_OFFSET, w, board_tex.shape[0])
    # the texture's middle `rows` rows span the board's height h
    size = board_tex.shape[0]
    rows = round(size * h / w)
    Hb = H @ np.array([[1, 0, 0], [0, 1, (size - rows) / 2], [0, 0, 1.0]])
    front = cv2.warpPerspective(board_tex[:rows], Hb, (cam.width, cam.height))
    mask = cv2.warpPerspective(np.full((rows, size), 255, np.uint8), Hb, (cam.width, cam.height))
    rgb = np.where(mask[..., None] > 127, front, back)
    return CameraView(rgb=rgb, T_world_cam=T_world_cam, K=cam.K, stamp=0.0)


def board_fringe(points: Array, tol: float = 0.004) -> Array:
    """Of points (N, 3): those on the board's plane (within `tol` m) but more than `tol` m
    outside its outline, where no surface is: the matcher's foreground fattening."""
    e1, e2, n = plane_axes()
    rel = points - (PLANE_POINT + n * BOARD_OFFSET)
    on = np.abs(rel @ n) <= tol
    w, h = BOARD_SIZE
    out = (np.abs(rel @ e1) > w / 2 + tol) | (np.abs(rel @ e2) > h / 2 + tol)
    return on & out


def board_inside(points: Array, tol: float = 0.004) -> Array:
    """Of points (N, 3): those on the board (within `tol` m of its plane, inside its outline)."""
    e1, e2, n = plane_axes()
    rel = points - (PLANE_POINT + n * BOARD_OFFSET)
    w, h = BOARD_SIZE
    return (np.abs(rel @ n) <= tol) & (np.abs(rel @ e1) <= w / 2) & (np.abs(rel @ e2) <= h / 2)


def plane_distance(points: Array) -> Array:
    _, _, n = plane_axes()
    return np.abs((points - PLANE_POINT) @ n)


def look_at(position: Array, target: Array) -> Array:
    """Camera pose T_world_cam (4, 4), OpenCV axes, at `position` looking at `target`."""
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = position
    return T


def detection(mask: np.ndarray, label: str = "apple", band: str = "red") -> Detection2D:
    """A detection of score 1 with this mask (H, W) and its bounding box."""
    ys, xs = np.nonzero(mask)
    box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
    return Detection2D(box=box, mask=mask, score=1.0, label=label, band=band)
