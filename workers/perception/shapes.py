"""Shape fits that turn an object's visible surface points into its centre (world frame, m).

Round objects get a sphere of known radius fitted to the points, kept only on the far side of
the points from the cameras (a visible surface bulges towards the camera; a small cap of points
fits a sphere on either side of it). Upright objects (mugs, cans, boxes standing on something)
get their axis under the centroid of the top face and their height between the top face and
the support below it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from hyreach.se3 import Array

TOP_BAND = 0.008  # m: points this close below the highest are the top face
SUPPORT_RING = (0.01, 0.06)  # m beyond the object's radius: where its support is looked for
SUPPORT_RADIUS = 0.25  # m around the axis: where the support's level is looked for otherwise


def largest_cluster(points: Array, cell: float = 0.01) -> Array:
    """The points (M, 3) of the largest group of `points` (N, 3) linked through touching
    `cell`-metre voxels (26-connected): a mask bleeding onto something else of the same colour
    adds a separate group, which this drops."""
    if len(points) < 10:
        return points
    idx = np.floor((points - points.min(axis=0)) / cell).astype(np.int64)
    shape = idx.max(axis=0) + 1
    if int(np.prod(shape)) > 8_000_000:  # a far outlier: a coarser lattice still separates
        return largest_cluster(points, cell * 2)
    occupied = np.zeros(shape, dtype=bool)
    occupied[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    labels, n = ndimage.label(occupied, structure=np.ones((3, 3, 3)))
    if n <= 1:
        return points
    lab = labels[idx[:, 0], idx[:, 1], idx[:, 2]]
    return points[lab == np.bincount(lab).argmax()]


def fit_sphere(points: Array) -> tuple[Array, float]:
    """Least-squares sphere (centre (3,), radius) through points (N >= 4, 3)."""
    A = np.c_[2 * points, np.ones(len(points))]
    b = (points**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r = float(np.sqrt(max(sol[3] + c @ c, 0.0)))
    return c, r


def fit_sphere_radius(points: Array, radius: float, start: Array, iterations: int = 20) -> Array:
    """Centre (3,) of the sphere of known `radius` m best fitting points (N, 3) in the least
    squares of |p - c| - radius (Gauss-Newton from `start`)."""
    c = np.asarray(start, dtype=float).copy()
    for _ in range(iterations):
        d = points - c
        n = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        J = -d / n[:, None]
        step = np.linalg.lstsq(J, -(n - radius), rcond=None)[0]
        c += step
        if np.linalg.norm(step) < 1e-5:
            break
    return c


def _rms(points: Array, centre: Array, radius: float) -> float:
    return float(np.sqrt(np.mean((np.linalg.norm(points - centre, axis=1) - radius) ** 2)))


def round_centre(points: Array, radius: float, view_dir: Array) -> Array:
    """Centre (3,) of a round object of `radius` m from its visible surface points (N, 3) seen
    along the mean unit viewing direction `view_dir` (3,) (camera towards the points).

    Two fits start on either side of the points' best plane; only centres on the far side
    (further along `view_dir` than the points' centroid) count, the better of those wins. With
    no such fit, the centroid pushed back by the radius along the points' outward normal."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    normal = vt[2] if float(vt[2] @ view_dir) >= 0 else -vt[2]  # pointing away from cameras
    best: tuple[float, Array] | None = None
    for start in (centroid + normal * radius, centroid + view_dir * 0.5 * radius):
        c = fit_sphere_radius(points, radius, start)
        far = float((c - centroid) @ view_dir) > 0.2 * radius
        near_start = float(np.linalg.norm(c - centroid)) < 1.5 * radius
        if far and near_start:
            err = _rms(points, c, radius)
            if best is None or err < best[0]:
                best = (err, c)
    return best[1] if best is not None else centroid + normal * radius


def _support_level(z: Array, min_count: int) -> float | None:
    """The height (m) of the highest well-populated 5 mm level among heights z (N,) below an
    object (an object rests on the highest surface under it): the highest bin holding at least
    `min_count` and a quarter of the fullest bin's points (the median height within 7.5 mm of
    it); None when none does."""
    if len(z) < min_count:
        return None
    edges = np.arange(z.min(), z.max() + 0.01, 0.005)
    counts, edges = np.histogram(z, bins=edges)
    ok = np.flatnonzero((counts >= min_count) & (counts >= 0.25 * counts.max()))
    if len(ok) == 0:
        return None
    centre = edges[ok[-1]] + 0.0025
    return float(np.median(z[np.abs(z - centre) <= 0.0075]))


def upright_centre(
    points: Array, scene_points: Array, radius: float, width: float = 0.0
) -> tuple[Array, float, float] | None:
    """Centre (3,), horizontal radius (m) and height (m) of an upright object from its visible
    surface points (N, 3), or None when its top face is not seen.

    The axis passes through the centroid of the top face (points within `TOP_BAND` of the
    highest); the radius is the top face's extent, or the silhouettes' half `width` (m, 0 when
    unknown) when that is larger (a plain top face is matched only in part); the bottom is the
    support (`_support_level`) of `scene_points` (M, 3) (the rest of the reconstruction) in a
    ring just outside the object and below its top; else of those within `SUPPORT_RADIUS` (if
    at most four radii or 15 cm down); else the lowest visible point of the object when its
    sides are seen; else a height of twice the radius."""
    z = points[:, 2]
    z_top = float(np.percentile(z, 98))
    top = points[z >= z_top - TOP_BAND]
    if len(top) < 10:
        return None
    axis = top[:, :2].mean(axis=0)
    r_top = float(np.percentile(np.linalg.norm(top[:, :2] - axis, axis=1), 95))
    r = max(r_top if len(top) >= 30 else max(r_top, radius), width)
    lowest = float(np.percentile(z, 2))
    below = min(lowest, z_top - 0.02) + 0.005
    bottom = None
    if len(scene_points):
        d = np.linalg.norm(scene_points[:, :2] - axis, axis=1)
        inner = max(r, 0.7 * radius)  # a partly seen top face understates the radius
        ring = scene_points[
            (d > inner + SUPPORT_RING[0])
            & (d < inner + SUPPORT_RING[1])
            & (scene_points[:, 2] < below)
        ]
        bottom = _support_level(ring[:, 2], 10)
        if bottom is None:  # the support's level further out
            wide = scene_points[(d < SUPPORT_RADIUS) & (scene_points[:, 2] < below), 2]
            level = _support_level(wide, 30)
            if level is not None and level >= z_top - max(4 * r, 0.15):
                bottom = level
    if bottom is None:
        bottom = lowest if z_top - lowest > 0.02 else z_top - 2 * r
    height = z_top - bottom
    centre = np.array([axis[0], axis[1], 0.5 * (z_top + bottom)])
    return centre, r, height
