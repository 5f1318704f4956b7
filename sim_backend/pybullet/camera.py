"""The tip camera: OpenCV-convention camera poses to PyBullet view/projection matrices and
rendering with the TinyRenderer (CPU, no GPU needed)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hyreach.arm_description import CameraSpec
from hyreach.scene.schema import Lighting
from hyreach.se3 import Array


def camera_from_tip(T_world_tip: Array, camera: CameraSpec) -> Array:
    """T_world_cam (4, 4), OpenCV axes: the camera sits `forward_offset` ahead of the tip and
    looks along the tip tangent (tip z), its x/y axes are the tip's x/y axes."""
    T = T_world_tip.copy()
    T[:3, 3] = T_world_tip[:3, 3] + T_world_tip[:3, 2] * camera.forward_offset
    return T


def view_matrix(T_world_cam: Array) -> list[float]:
    """PyBullet (OpenGL, column-major) view matrix for an OpenCV camera pose."""
    R = T_world_cam[:3, :3]
    p = T_world_cam[:3, 3]
    R_gl = R @ np.diag([1.0, -1.0, -1.0])  # OpenGL camera: x right, y up, looks along -z
    V = np.eye(4)
    V[:3, :3] = R_gl.T
    V[:3, 3] = -R_gl.T @ p
    return [float(x) for x in V.T.reshape(-1)]


def projection_matrix(camera: CameraSpec) -> list[float]:
    """PyBullet projection matrix matching the camera's pinhole intrinsics."""
    aspect = camera.width / camera.height
    n, f = camera.near, camera.far
    t = np.tan(np.radians(camera.vfov_deg) / 2)
    P = np.zeros((4, 4))
    P[0, 0] = 1 / (aspect * t)
    P[1, 1] = 1 / t
    P[2, 2] = -(f + n) / (f - n)
    P[2, 3] = -2 * f * n / (f - n)
    P[3, 2] = -1.0
    return [float(x) for x in P.T.reshape(-1)]


@dataclass(frozen=True)
class Frame:
    """A rendered frame: `rgb` (H, W, 3) uint8 and, when asked for, metric `depth` (H, W) m
    along the optical axis and the PyBullet body id per pixel `segmentation` (H, W) int."""

    rgb: np.ndarray
    depth: np.ndarray | None = None
    segmentation: np.ndarray | None = None


def render(
    pb: Any,
    T_world_cam: Array,
    camera: CameraSpec,
    lighting: Lighting,
    with_truth: bool = False,
    width: int | None = None,
    height: int | None = None,
) -> Frame:
    """Render from `T_world_cam` with the scene's lighting (shadows as configured)."""
    w = width or camera.width
    h = height or camera.height
    spec = (
        camera
        if (w, h) == (camera.width, camera.height)
        else camera.model_copy(update={"width": w, "height": h})
    )
    flags = 0 if with_truth else pb.ER_NO_SEGMENTATION_MASK
    _, _, rgba, depth_buf, seg = pb.getCameraImage(
        w,
        h,
        viewMatrix=view_matrix(T_world_cam),
        projectionMatrix=projection_matrix(spec),
        renderer=pb.ER_TINY_RENDERER,
        shadow=1 if lighting.shadows else 0,
        lightDirection=list(lighting.direction),
        lightColor=list(lighting.color),
        lightAmbientCoeff=lighting.ambient,
        lightDiffuseCoeff=lighting.diffuse,
        lightSpecularCoeff=lighting.specular,
        flags=flags,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    if not with_truth:
        return Frame(rgb=rgb)
    d = np.asarray(depth_buf, dtype=np.float64).reshape(h, w)
    n, f = camera.near, camera.far
    depth = f * n / (f - (f - n) * d)
    segmentation = np.asarray(seg, dtype=np.int64).reshape(h, w)
    return Frame(rgb=rgb, depth=depth, segmentation=segmentation)
