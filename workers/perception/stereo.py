"""Two-view stereo with known camera poses: rectify a pair by a common virtual rotation, run
OpenCV's semi-global matching, and return the depth seen from the first view.

Frames: camera poses `T_world_cam` (4, 4) in OpenCV axes (x right, y down, z along the optical
axis); depths are metres along the first camera's optical axis, on its original pixel grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from hyreach.se3 import Array
from hyreach.state import CameraView


@dataclass(frozen=True)
class StereoSettings:
    """Semi-global matching settings; depths in metres, pixels at the original resolution."""

    min_depth: float = 0.15
    max_depth: float = 1.2
    block: int = 5
    uniqueness: int = 8
    speckle_window: int = 60
    speckle_range: int = 2
    canvas: int = 480
    min_baseline: float = 0.02
    max_baseline: float = 0.14
    max_angle_deg: float = 25.0


@dataclass(frozen=True)
class PairDepth:
    """Depth (H, W) m of view `ref` from the pair (ref, other); NaN where no match."""

    ref: int
    other: int
    depth: NDArray[np.float32]
    baseline: float


def rectifying_rotation(T_a: Array, T_b: Array) -> Array:
    """World-from-rectified rotation (3, 3): x along the baseline from camera a to camera b,
    z the mean optical axis made orthogonal to it, y = z cross x."""
    x = T_b[:3, 3] - T_a[:3, 3]
    x /= np.linalg.norm(x)
    z = T_a[:3, 2] + T_b[:3, 2]
    z -= x * (z @ x)
    z /= np.linalg.norm(z)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _homography(K: Array, R_world_cam: Array, K_new: Array, R_world_rect: Array) -> Array:
    """Pixel map original -> rectified for a pure rotation of the camera."""
    return K_new @ R_world_rect.T @ R_world_cam @ np.linalg.inv(K)


def _canvas(
    a: CameraView, b: CameraView, R: Array, f: float, limit: int
) -> tuple[Array, tuple[int, int]] | None:
    """Rectified intrinsics and image size (w, h): the tight box around both warped images,
    at most `limit` pixels a side; None when an image corner falls behind the rectified
    camera (the views point too far apart to rectify)."""
    K0 = np.array([[f, 0, 0], [0, f, 0], [0, 0, 1.0]])
    corners = []
    for v in (a, b):
        h, w = v.rgb.shape[:2]
        c = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], dtype=float).T
        q = _homography(v.K, v.T_world_cam[:3, :3], K0, R) @ c
        if np.any(q[2] <= 1e-6):
            return None
        corners.append((q[:2] / q[2]).T)
    pts = np.concatenate(corners)
    lo = np.maximum(pts.min(axis=0), -limit / 2)
    hi = np.minimum(pts.max(axis=0), limit / 2)
    size = (int(np.ceil(hi[0] - lo[0])), int(np.ceil(hi[1] - lo[1])))
    if min(size) < 32:
        return None
    K_new = np.array([[f, 0, -lo[0]], [0, f, -lo[1]], [0, 0, 1.0]])
    return K_new, size


def pair_depth(
    a: CameraView, b: CameraView, ref: int, other: int, settings: StereoSettings
) -> PairDepth:
    """Depth of view `a` from the stereo pair (a, b)."""
    s = settings
    R = rectifying_rotation(a.T_world_cam, b.T_world_cam)
    baseline = float(np.linalg.norm(b.T_world_cam[:3, 3] - a.T_world_cam[:3, 3]))
    f = float(a.K[0, 0])
    canvas = _canvas(a, b, R, f, s.canvas)
    if canvas is None:
        h, w = a.rgb.shape[:2]
        return PairDepth(ref, other, np.full((h, w), np.nan, np.float32), baseline)
    K_new, size = canvas
    Ha = _homography(a.K, a.T_world_cam[:3, :3], K_new, R)
    Hb = _homography(b.K, b.T_world_cam[:3, :3], K_new, R)
    ga = cv2.cvtColor(a.rgb, cv2.COLOR_RGB2GRAY)
    gb = cv2.cvtColor(b.rgb, cv2.COLOR_RGB2GRAY)
    ra = cv2.warpPerspective(ga, Ha, size, flags=cv2.INTER_LINEAR)
    rb = cv2.warpPerspective(gb, Hb, size, flags=cv2.INTER_LINEAR)
    valid_a = cv2.warpPerspective(np.full_like(ga, 255), Ha, size, flags=cv2.INTER_NEAREST)
    d_min = f * baseline / s.max_depth
    d_max = f * baseline / s.min_depth
    min_disp = int(np.floor(d_min))
    num = int(np.ceil((d_max - min_disp) / 16.0)) * 16
    num = max(16, min(num, 16 * 16))
    room = size[0] - min_disp - s.block - 1  # SGBM needs the search range inside the image
    if room < 16:
        h, w = a.rgb.shape[:2]
        return PairDepth(ref, other, np.full((h, w), np.nan, np.float32), baseline)
    num = min(num, int(room // 16) * 16)
    sgbm = cv2.StereoSGBM_create(  # type: ignore[attr-defined]
        minDisparity=min_disp,
        numDisparities=num,
        blockSize=s.block,
        P1=8 * s.block * s.block,
        P2=32 * s.block * s.block,
        disp12MaxDiff=1,
        uniquenessRatio=s.uniqueness,
        speckleWindowSize=s.speckle_window,
        speckleRange=s.speckle_range,
        mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    )
    disp = sgbm.compute(ra, rb).astype(np.float32) / 16.0
    ok = (disp > min_disp) & (valid_a > 0)
    # the rectified point's depth along the rectified z, then along a's optical axis
    h, w = a.rgb.shape[:2]
    pu, pv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pix = np.stack([pu.ravel(), pv.ravel(), np.ones(pu.size)])
    rect = Ha @ pix
    ru, rv = rect[0] / rect[2], rect[1] / rect[2]
    d = cv2.remap(
        np.where(ok, disp, np.nan).astype(np.float32),
        ru.reshape(h, w).astype(np.float32),
        rv.reshape(h, w).astype(np.float32),
        interpolation=cv2.INTER_NEAREST,
        borderValue=float("nan"),
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        z_rect = f * baseline / d  # NaN/inf where no match
    ray_rect = np.linalg.inv(K_new) @ np.stack([ru, rv, np.ones_like(ru)])
    ray_rect = ray_rect / ray_rect[2]  # z_rect = 1
    ray_cam = (a.T_world_cam[:3, :3].T @ R) @ ray_rect  # same ray in a's camera frame
    depth = z_rect.reshape(-1) * ray_cam[2]
    depth = depth.reshape(h, w).astype(np.float32)
    depth[~np.isfinite(depth) | (depth < s.min_depth) | (depth > s.max_depth)] = np.nan
    return PairDepth(ref, other, depth, baseline)


def pair_graph(
    views: list[CameraView], settings: StereoSettings, per_view: int = 3
) -> list[tuple[int, int]]:
    """Stereo pairs (i, j): for each view, its `per_view` best partners by baseline within
    [min_baseline, max_baseline] m, mostly across the view (not along it), and optical axes
    within `max_angle_deg`, preferring baselines near the middle of that range."""
    s = settings
    C = np.array([v.T_world_cam[:3, 3] for v in views])
    Z = np.array([v.T_world_cam[:3, 2] for v in views])
    target = 0.5 * (s.min_baseline + s.max_baseline)
    pairs: list[tuple[int, int]] = []
    for i in range(len(views)):
        b = np.linalg.norm(C - C[i], axis=1)
        ang = np.degrees(np.arccos(np.clip(Z @ Z[i], -1, 1)))
        ok = (b >= s.min_baseline) & (b <= s.max_baseline) & (ang <= s.max_angle_deg)
        ok[i] = False
        along = np.abs(((C - C[i]) / np.maximum(b, 1e-9)[:, None]) @ Z[i])
        ok &= along < 0.7  # a baseline mostly along the view cannot be rectified well
        cand = np.flatnonzero(ok)
        cand = cand[np.argsort(np.abs(b[cand] - target))][:per_view]
        pairs.extend((i, int(j)) for j in cand)
    return pairs
