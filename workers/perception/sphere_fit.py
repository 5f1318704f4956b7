"""A compact object's centre and radius from its masks in several views, with occlusion.

The object is modelled as a sphere (centre c (3,) m, radius r m, world frame). In every view
that detected it, each pixel of the mask must see the sphere: its ray must pass within r of c,
else the pixel costs how far it misses. Each pixel near the mask but outside it must not see
the sphere where the view could have seen it: where the sphere's front along the pixel's ray is
no deeper than the nearest reconstructed surface there (`visibility.ViewDepths`), a covering
pixel costs how deep inside the disc its ray passes. Behind a nearer surface (the rim of a
hole, a leaf) the sphere may extend unseen, so a mask clipped by an occluder neither shrinks
nor shifts the fit, as it does the enclosing circle of `silhouettes.sphere_from_silhouettes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.optimize import least_squares

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.visibility import VISIBLE_TOLERANCE, ViewDepths

RING_PX = 12  # px around a mask whose pixels must not see the sphere where they could
STRIDE = 2  # px between the pixels used (320 x 240 views: masks of a few hundred pixels)


@dataclass(frozen=True)
class _Pixels:
    """One view's pixels used by the fit: camera centre (3,), unit world rays (P, 3), whether
    each is in the mask (P,), the nearest reconstructed depth there (P,) m, and the view's
    optical axis (3,)."""

    origin: Array
    rays: Array
    in_mask: NDArray[np.bool_]
    near: Array
    axis: Array


def _pixels(view: CameraView, mask: NDArray[np.bool_], near: Array) -> _Pixels:
    ring = ndimage.binary_dilation(mask, iterations=RING_PX)
    grid = np.zeros_like(mask)
    grid[::STRIDE, ::STRIDE] = True
    vs, us = np.nonzero(ring & grid)
    K_inv = np.linalg.inv(view.K)
    R = view.T_world_cam[:3, :3]
    rays = np.stack([us, vs, np.ones_like(us)], axis=1).astype(float) @ K_inv.T @ R.T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    return _Pixels(view.T_world_cam[:3, 3].copy(), rays, mask[vs, us], near[vs, us], R[:, 2])


def _residuals(p: Array, pix: list[_Pixels]) -> Array:
    c, r = p[:3], p[3]
    out = []
    for px in pix:
        a = c - px.origin
        t = px.rays @ a  # (P,) along each ray to the point nearest c
        dist = np.sqrt(np.maximum(a @ a - t * t, 0.0))
        miss = np.where(px.in_mask, np.maximum(dist - r, 0.0), 0.0)
        front = (t - np.sqrt(np.maximum(r * r - dist * dist, 0.0))) * (px.rays @ px.axis)
        seen = (~px.in_mask) & (dist < r) & (t > 0) & (front <= px.near + VISIBLE_TOLERANCE)
        extra = np.where(seen, r - dist, 0.0)
        n = max(1.0, float(np.sqrt(px.in_mask.sum())))  # each view weighs alike
        out += [miss / n, extra / n]
    return np.concatenate(out)


def fit_visible_sphere(
    views: list[CameraView],
    masks: list[tuple[int, NDArray[np.bool_]]],
    depths: ViewDepths,
    starts: list[tuple[Array, float]],
    radius_range: tuple[float, float],
) -> tuple[Array, float, float] | None:
    """Centre (3,) m, radius m and the fit's RMS residual (m) of the sphere best explaining the
    (view index, mask (H, W)) pairs, from each (centre (3,), radius) start, radius within
    `radius_range` m; None with fewer than two masks."""
    if len({i for i, _ in masks}) < 2 or not starts:
        return None
    pix = [_pixels(views[i], m, depths.near(i)) for i, m in masks]
    lo, hi = radius_range
    best: tuple[float, Array, float] | None = None
    for c0, r0 in starts:
        x0 = np.r_[np.asarray(c0, float), np.clip(r0, lo * 1.001, hi * 0.999)]
        sol = least_squares(
            _residuals,
            x0,
            args=(pix,),
            bounds=([-np.inf] * 3 + [lo], [np.inf] * 3 + [hi]),
            diff_step=1e-3,
            max_nfev=60,
        )
        cost = float(np.sqrt(np.mean(sol.fun**2)))
        if best is None or cost < best[0]:
            best = (cost, sol.x[:3].copy(), float(sol.x[3]))
    assert best is not None
    return best[1], best[2], best[0]
