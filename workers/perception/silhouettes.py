"""A round object's centre from its silhouettes alone (for objects stereo gives no points on).

A sphere's silhouette is a disc whose centre lies (nearly) on the ray to the sphere's centre and
whose angular radius alpha satisfies sin(alpha) = R / distance. An occluded silhouette (the
object seen through a gap, or over an edge) is a part of that disc: its enclosing circle is
smaller and off-centre, and its ray misses the centre. So the rays that meet in one point are
those of complete silhouettes, and only they locate the centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.detection.detector import Detection2D

MIN_ANGLE = np.radians(2.0)  # rad between two rays for their meeting point to count
# weight of a silhouette's size residual against its ray's lateral one (measured on the built-in
# scenes: 0.3 lets nearly parallel rays of complete silhouettes drift in depth)
SIZE_WEIGHT = 1.0


@dataclass(frozen=True)
class SilhouetteRay:
    """The ray from camera centre `origin` (3,) m along unit `direction` (3,) through the centre
    of a mask's enclosing circle, its angular radius `alpha` (rad) and the mask's area (px)."""

    origin: Array
    direction: Array
    alpha: float
    area: float


def silhouette_ray(view: CameraView, det: Detection2D) -> SilhouetteRay | None:
    """The enclosing-circle ray of one detection; None for a mask of under 3 pixels."""
    ys, xs = np.nonzero(det.mask)
    if len(xs) < 3:
        return None
    (cx, cy), r_px = cv2.minEnclosingCircle(np.stack([xs, ys], axis=1).astype(np.float32))
    K_inv = np.linalg.inv(view.K)
    R = view.T_world_cam[:3, :3]
    d = R @ (K_inv @ np.array([cx, cy, 1.0]))
    edge = R @ (K_inv @ np.array([cx + r_px, cy, 1.0]))
    d, edge = d / np.linalg.norm(d), edge / np.linalg.norm(edge)
    alpha = float(np.arccos(np.clip(d @ edge, -1.0, 1.0)))
    return SilhouetteRay(view.T_world_cam[:3, 3].copy(), d, alpha, float(len(xs)))


def ray_distance(x: Array, ray: SilhouetteRay) -> float:
    """Distance (m) from point x (3,) to the ray's line."""
    d = ray.direction
    return float(np.linalg.norm((np.eye(3) - np.outer(d, d)) @ (x - ray.origin)))


def closest_point(rays: list[SilhouetteRay], weights: list[float]) -> Array:
    """The point (3,) minimising the weighted squared distances to the rays' lines."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for ray, w in zip(rays, weights, strict=True):
        P = w * (np.eye(3) - np.outer(ray.direction, ray.direction))
        A += P
        b += P @ ray.origin
    return np.asarray(np.linalg.lstsq(A, b, rcond=None)[0], dtype=float)


def _radius_at(x: Array, ray: SilhouetteRay) -> float:
    return float(np.linalg.norm(x - ray.origin) * np.sin(ray.alpha))


def _joint_fit(rays: list[SilhouetteRay], x0: Array, r0: float) -> tuple[Array, float]:
    """Sphere (centre, radius) whose centre lies on the rays and whose size matches each
    silhouette's: least squares over lateral ray distances and radius residuals (m, the latter
    weighted by `SIZE_WEIGHT`)."""

    origins = np.array([ray.origin for ray in rays], dtype=float)  # (n, 3)
    dirs = np.array([ray.direction for ray in rays], dtype=float)  # (n, 3)
    sin_alpha = np.sin([ray.alpha for ray in rays])  # (n,)
    n = len(rays)

    def parts(p: Array) -> tuple[Array, Array, Array, Array]:
        rel = p[:3] - origins
        lateral = rel - np.einsum("ij,ij->i", rel, dirs)[:, None] * dirs
        return rel, np.linalg.norm(rel, axis=1), lateral, np.linalg.norm(lateral, axis=1)

    def residuals(p: Array) -> Array:
        _, dist, _, lat = parts(p)
        return np.r_[lat, SIZE_WEIGHT * (dist * sin_alpha - p[3])]

    def jacobian(p: Array) -> Array:
        # d|P (c - o)|/dc = P (c - o) / |.|; d(|c - o| sin a - r)/dc = sin a (c - o) / |c - o|
        rel, dist, lateral, lat = parts(p)
        J = np.zeros((2 * n, 4))
        J[:n, :3] = lateral / np.maximum(lat, 1e-12)[:, None]
        J[n:, :3] = SIZE_WEIGHT * sin_alpha[:, None] * rel / np.maximum(dist, 1e-12)[:, None]
        J[n:, 3] = -SIZE_WEIGHT
        return J

    sol = least_squares(residuals, np.r_[x0, r0], jac=jacobian, method="lm", max_nfev=200)
    return np.asarray(sol.x[:3], dtype=float), float(sol.x[3])


def sphere_from_silhouettes(
    rays: list[SilhouetteRay], tolerance: float = 0.004, size_tolerance: float = 0.1
) -> tuple[Array, float, float] | None:
    """Centre (3,), radius (m) and the widest angle (rad) between the rays of the supporting
    silhouettes of a sphere seen in `rays` (several views), or None when no two of them agree.

    Each pair of rays at least `MIN_ANGLE` apart proposes a sphere (`_joint_fit`: its centre on
    both rays, its size matching both silhouettes); the rays within `tolerance` m of its centre
    whose silhouettes match its size within `size_tolerance` support it. The proposal with the
    most supporters wins, ties to the larger sphere (partial silhouettes make smaller ones),
    refitted over its supporters."""
    proposals: list[tuple[float, float, list[int]]] = []
    for a in range(len(rays)):
        for b in range(a + 1, len(rays)):
            if float(rays[a].direction @ rays[b].direction) > np.cos(MIN_ANGLE):
                continue  # (nearly) parallel rays fix no depth
            pair = [rays[a], rays[b]]
            x0 = closest_point(pair, [1.0, 1.0])
            x, r = _joint_fit(pair, x0, float(np.mean([_radius_at(x0, q) for q in pair])))
            if r <= 0 or any(float((x - q.origin) @ q.direction) <= r for q in pair):
                continue
            members = [
                k
                for k, q in enumerate(rays)
                if ray_distance(x, q) <= tolerance
                and abs(_radius_at(x, q) - r) <= size_tolerance * r
            ]
            if len(members) >= 2:
                proposals.append((r, float(sum(rays[k].area for k in members)), members))
    if not proposals:
        return None
    _, _, members = max(proposals, key=lambda p: (len(p[2]), p[0]))
    support = [rays[k] for k in members]
    x0 = closest_point(support, [q.area for q in support])
    x, r = _joint_fit(support, x0, float(np.median([_radius_at(x0, q) for q in support])))
    dirs = np.array([q.direction for q in support])
    spread = float(np.arccos(np.clip((dirs @ dirs.T).min(), -1.0, 1.0)))
    return x, r, spread
