"""Signed distances (m) from world points to scene primitives; negative inside.

Used to voxelise scenes into ground-truth grids (simulator side) and to score distances.
Rotations follow the scene schema: R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import numpy as np

from hyreach.scene.schema import Box, Capsule, Cylinder, Primitive, Sphere
from hyreach.se3 import Array, rot_x, rot_y, rot_z


def primitive_rotation(prim: Primitive) -> Array:
    """World-from-local rotation (3, 3) of a primitive."""
    r, p, y = prim.rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def to_local(prim: Primitive, points: Array) -> Array:
    """World points (..., 3) -> the primitive's local frame."""
    R = primitive_rotation(prim)
    return (np.asarray(points, dtype=float) - np.asarray(prim.position)) @ R


def signed_distance(prim: Primitive, points: Array) -> Array:
    """Signed distance (...,) m from points (..., 3) to the primitive's surface."""
    q = to_local(prim, points)
    if isinstance(prim, Sphere):
        return np.linalg.norm(q, axis=-1) - prim.radius
    if isinstance(prim, Box):
        d = np.abs(q) - np.asarray(prim.size) / 2
        outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
        return outside + np.minimum(d.max(axis=-1), 0.0)
    if isinstance(prim, Cylinder):
        d = np.stack(
            [np.hypot(q[..., 0], q[..., 1]) - prim.radius, np.abs(q[..., 2]) - prim.length / 2], -1
        )
        return np.linalg.norm(np.maximum(d, 0.0), axis=-1) + np.minimum(d.max(axis=-1), 0.0)
    if isinstance(prim, Capsule):
        z = np.clip(q[..., 2], -prim.length / 2, prim.length / 2)
        axis_pt = np.stack([np.zeros_like(z), np.zeros_like(z), z], -1)
        return np.linalg.norm(q - axis_pt, axis=-1) - prim.radius
    raise TypeError(f"unknown primitive {type(prim).__name__}")


def bounding_box(prim: Primitive) -> tuple[Array, Array]:
    """World-axis-aligned bounds (lower (3,), upper (3,)) m of a primitive."""
    if isinstance(prim, Sphere):
        half = np.full(3, prim.radius)
    else:
        if isinstance(prim, Box):
            local = np.asarray(prim.size) / 2
        else:
            cap = prim.radius if isinstance(prim, Capsule) else 0.0
            local = np.array([prim.radius, prim.radius, prim.length / 2 + cap])
        half = np.abs(primitive_rotation(prim)) @ local
    c = np.asarray(prim.position, dtype=float)
    return c - half, c + half
