"""Cross-sections of scene primitives with the arm's plane, as convex 2D outlines.

A box's section is exact (the hull of where its vertex-to-vertex segments cross the plane), a
cylinder's is that of an inscribed 24-sided prism, a sphere's is its circle, and a capsule's is
the hull of the circles cut from spheres along its axis (including where the axis crosses the
plane). Orientations are roll-pitch-yaw with PyBullet's convention R = Rz(yaw) Ry(pitch)
Rx(roll); cylinders and capsules lie along their local z axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.scene.schema import Box, Capsule, Cylinder, Primitive, Sphere
from hyreach.se3 import Array, rot_x, rot_y, rot_z
from sim_backend.planar.geometry import PlanarGeometry

_PRISM_SIDES = 24
_CIRCLE_POINTS = 16
_AXIS_SAMPLES = 9
_MIN_AREA = 1e-8  # m^2; thinner sections (a plane grazing a face) are dropped


@dataclass(frozen=True)
class Section:
    """A primitive's cut by the plane: a circle (`radius` > 0, centre `points[0]`) or a convex
    polygon whose hull is `points` (k, 2), in 2D plane coordinates (m)."""

    name: str
    points: Array
    radius: float = 0.0


def rpy_matrix(rpy: tuple[float, float, float]) -> Array:
    """Roll-pitch-yaw (rad) -> rotation (3, 3), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def _polyhedron_section(vertices: Array, plane: PlanarGeometry) -> Array:
    """2D points whose hull is the plane's cut of the convex hull of `vertices` (V, 3)."""
    d = vertices @ plane.n - plane.offset
    on = np.abs(d) < 1e-12
    below, above = np.flatnonzero(d < 0), np.flatnonzero(d > 0)
    pts = [vertices[on]]
    if below.size and above.size:
        i = np.repeat(below, above.size)
        j = np.tile(above, below.size)
        t = (d[i] / (d[i] - d[j]))[:, None]
        pts.append(vertices[i] + t * (vertices[j] - vertices[i]))
    return plane.to_2d(np.concatenate(pts))


def _sphere_circles(centres: Array, radius: float, plane: PlanarGeometry) -> Array:
    """2D points outlining the circles cut from spheres of `radius` at `centres` (S, 3)."""
    d = centres @ plane.n - plane.offset
    keep = np.abs(d) < radius
    if not keep.any():
        return np.zeros((0, 2))
    rho = np.sqrt(radius**2 - d[keep] ** 2)
    a = np.linspace(0.0, 2 * np.pi, _CIRCLE_POINTS, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)  # (C, 2)
    c2 = plane.to_2d(centres[keep])
    return (c2[:, None, :] + rho[:, None, None] * ring[None]).reshape(-1, 2)


def _area(points: Array) -> float:
    """Area (m^2) of the convex hull of 2D `points` (k, 2) (monotone chain)."""
    if len(points) < 3:
        return 0.0
    pts = sorted(map(tuple, np.round(points, 12)))

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0:
                    break
                out.pop()
            out.append(p)
        return out

    hull = np.array(half(pts)[:-1] + half(pts[::-1])[:-1])
    if len(hull) < 3:
        return 0.0
    x, y = hull[:, 0], hull[:, 1]
    return float(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def section(prim: Primitive, plane: PlanarGeometry) -> Section | None:
    """The cut of `prim` by the plane, or None when it misses the plane (or only grazes it)."""
    c = np.asarray(prim.position, dtype=float)
    R = rpy_matrix(prim.rpy)
    dist = float(c @ plane.n - plane.offset)
    if isinstance(prim, Sphere):
        if abs(dist) >= prim.radius:
            return None
        rho = float(np.sqrt(prim.radius**2 - dist**2))
        return Section(prim.name, plane.to_2d(c)[None], rho) if rho > 1e-4 else None
    if isinstance(prim, Box):
        half = np.asarray(prim.size) / 2
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        pts = _polyhedron_section(c + (signs * half) @ R.T, plane)
    elif isinstance(prim, Cylinder):
        a = np.linspace(0.0, 2 * np.pi, _PRISM_SIDES, endpoint=False)
        ring = np.stack([prim.radius * np.cos(a), prim.radius * np.sin(a)], axis=1)
        ends = (-prim.length / 2, prim.length / 2)
        local = np.concatenate([np.c_[ring, np.full(len(a), z)] for z in ends])
        pts = _polyhedron_section(c + local @ R.T, plane)
    elif isinstance(prim, Capsule):
        axis = R[:, 2]
        s = list(np.linspace(-prim.length / 2, prim.length / 2, _AXIS_SAMPLES))
        along = float(axis @ plane.n)
        if abs(along) > 1e-12 and abs(-dist / along) <= prim.length / 2:
            s.append(-dist / along)  # where the axis crosses the plane: the widest circle
        pts = _sphere_circles(c + np.asarray(s)[:, None] * axis, prim.radius, plane)
    else:  # pragma: no cover - the schema's union is closed
        raise TypeError(f"unknown primitive {type(prim).__name__}")
    if _area(pts) < _MIN_AREA:
        return None
    return Section(prim.name, pts)
