"""Pictures for people: a third-person view of the arm in its scene and snapshot files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from sim_backend.pybullet.backend import PyBulletArm

EYE = (0.2, -1.3, 0.85)  # m, world frame: left of the table, above it
TARGET = (0.55, 0.0, 0.18)


def third_person_rgb(
    arm: PyBulletArm,
    width: int = 640,
    height: int = 480,
    eye: tuple[float, float, float] = EYE,
    target: tuple[float, float, float] = TARGET,
) -> np.ndarray:
    """RGB (height, width, 3) uint8 of the whole scene and arm from a fixed observer camera."""
    pb: Any = arm.client
    view = pb.computeViewMatrix(eye, target, [0, 0, 1])
    proj = pb.computeProjectionMatrixFOV(50.0, width / height, 0.05, 6.0)
    light = arm.scene_lighting
    _, _, rgba, _, _ = pb.getCameraImage(
        width,
        height,
        view,
        proj,
        renderer=pb.ER_TINY_RENDERER,
        shadow=1 if light.shadows else 0,
        lightDirection=list(light.direction),
        lightAmbientCoeff=light.ambient,
        lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular,
        flags=pb.ER_NO_SEGMENTATION_MASK,
    )
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()


def write_png(path: Path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 image as PNG (atomically) and return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
    tmp.replace(path)
    return path


def project_observer(
    points: np.ndarray,
    width: int = 640,
    height: int = 480,
    eye: tuple[float, float, float] = EYE,
    target: tuple[float, float, float] = TARGET,
    fov_deg: float = 50.0,
) -> np.ndarray:
    """Pixel coordinates (..., 2) of world points (..., 3) in `third_person_rgb`'s image."""
    e, t = np.asarray(eye, float), np.asarray(target, float)
    f = t - e
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    d = np.asarray(points, float) - e
    x, y, z = d @ right, d @ up, d @ f
    fy = (height / 2) / np.tan(np.radians(fov_deg) / 2)
    return np.stack([width / 2 + fy * x / z, height / 2 - fy * y / z], axis=-1)


def draw_path(rgb: np.ndarray, backbones: np.ndarray, tips: np.ndarray) -> np.ndarray:
    """Overlay backbone polylines (K, N, 3) of each waypoint, blue (start) to red (goal), and
    the tip trajectory (K, 3) on a third-person image."""
    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    k = len(backbones)
    for i, bb in enumerate(backbones):
        a = i / max(k - 1, 1)
        colour = (int(255 * (1 - a)), 60, int(255 * a))
        px = project_observer(bb).astype(np.int32)
        cv2.polylines(img, [px.reshape(-1, 1, 2)], False, colour, 1, cv2.LINE_AA)
    tp = project_observer(tips).astype(np.int32)
    cv2.polylines(img, [tp.reshape(-1, 1, 2)], False, (0, 220, 255), 2, cv2.LINE_AA)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
