"""The procedural plant: a `PlantSpec` and a seed -> primitives (stem, branches, leaves,
stalks) and the fruits as goal objects, plus the pose helpers scenes share.

World frame: z up, metres; orientations are roll-pitch-yaw in radians with PyBullet's
convention, R = Rz(yaw) Ry(pitch) Rx(roll). Capsules and cylinders lie along their local z.
The plant grows from `spec.base` upwards: a gently leaning stem of capsule segments, branches
(two capsule segments each) angled up and out in a phyllotactic spiral, thin box leaves (3 mm)
along each branch with random yaw/pitch/roll, and each fruit hung on a short stalk under a
lower branch near its tip, among the leaves. Every part stays above the table (z >= 0).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation

from hyreach.scene.schema import (
    Box,
    Capsule,
    Cylinder,
    GoalObject,
    Material,
    PlantSpec,
    Primitive,
    Sphere,
)
from hyreach.se3 import Array

LEAF_THICKNESS = 0.003  # m
STALK_RADIUS = 0.0025  # m
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))  # rad
_STEM_SEGMENTS = 4
_FRUIT_GAP = 0.01  # m between fruits
_BARK = Material(texture="bark", color=(0.38, 0.27, 0.16), texture_scale=0.1)
_LEAF_SHADES = ((0.20, 0.48, 0.14), (0.26, 0.55, 0.18), (0.17, 0.40, 0.12), (0.30, 0.52, 0.16))


def rpy_to_matrix(rpy: tuple[float, float, float] | Array) -> Array:
    """Roll-pitch-yaw (rad) -> rotation (3, 3), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix()


def matrix_to_rpy(R: Array) -> tuple[float, float, float]:
    """Rotation (3, 3) -> roll-pitch-yaw (rad), the inverse of `rpy_to_matrix`."""
    r, p, y = Rotation.from_matrix(R).as_euler("xyz")
    return float(r), float(p), float(y)


def _z_to(direction: Array) -> tuple[float, float, float]:
    """Roll-pitch-yaw of a frame whose local z axis points along `direction` (3,)."""
    d = direction / np.linalg.norm(direction)
    axis = np.cross([0.0, 0.0, 1.0], d)
    s, c = np.linalg.norm(axis), float(d[2])
    rotvec = np.zeros(3) if s < 1e-12 else axis / s * math.atan2(s, c)
    if s < 1e-12 and c < 0:
        rotvec = np.array([math.pi, 0.0, 0.0])
    return matrix_to_rpy(Rotation.from_rotvec(rotvec).as_matrix())


def aabb(prim: Primitive) -> tuple[Array, Array]:
    """World axis-aligned bounds (lower (3,), upper (3,)) of a primitive, in metres."""
    c = np.asarray(prim.position, dtype=float)
    R = rpy_to_matrix(prim.rpy)
    if isinstance(prim, Box):
        half = 0.5 * np.abs(R) @ np.asarray(prim.size, dtype=float)
    elif isinstance(prim, Sphere):
        half = np.full(3, prim.radius)
    else:
        a = np.abs(R[:, 2])
        side = np.sqrt(np.clip(1.0 - a**2, 0.0, None)) if isinstance(prim, Cylinder) else 1.0
        half = a * prim.length / 2 + prim.radius * side
    return c - half, c + half


def lowest_z(prim: Primitive) -> float:
    """The lowest world z (m) any point of the primitive reaches."""
    return float(aabb(prim)[0][2])


def moved(prim: Primitive, R: Array, t: Array, pivot: Array) -> Primitive:
    """The primitive rotated by `R` (3, 3) about the world point `pivot` (3,) and then
    translated by `t` (3,) m. An identity `R` keeps `rpy` bit-exact; a zero `t` with identity
    `R` keeps `position` bit-exact."""
    identity = bool(np.array_equal(R, np.eye(3)))
    p = np.asarray(prim.position, dtype=float)
    if not identity:
        p = pivot + R @ (p - pivot)
    if np.any(t != 0):
        p = p + t
    update: dict[str, object] = {"position": (float(p[0]), float(p[1]), float(p[2]))}
    if not identity:
        update["rpy"] = matrix_to_rpy(R @ rpy_to_matrix(prim.rpy))
    return prim.model_copy(update=update)


def _capsule(name: str, a: Array, b: Array, radius: float, material: Material) -> Capsule:
    """A capsule whose cylindrical part runs from `a` to `b` (3,) m."""
    mid = 0.5 * (a + b)
    return Capsule(
        name=name,
        position=(float(mid[0]), float(mid[1]), float(mid[2])),
        rpy=_z_to(b - a),
        radius=radius,
        length=max(float(np.linalg.norm(b - a)), 1e-4),
        material=material,
    )


def _along(points: list[Array], f: float) -> Array:
    """The point at arc-length fraction `f` in [0, 1] of a polyline."""
    seg = np.linalg.norm(np.diff(np.asarray(points), axis=0), axis=1)
    target = f * float(seg.sum())
    for a, b, s in zip(points[:-1], points[1:], seg, strict=True):
        if target <= s and s > 0:
            return a + (b - a) * (target / s)
        target -= s
    return points[-1]


def _direction(azimuth: float, elevation: float) -> Array:
    ce = math.cos(elevation)
    return np.array([ce * math.cos(azimuth), ce * math.sin(azimuth), math.sin(elevation)])


def _stem(
    spec: PlantSpec, rng: np.random.Generator, prefix: str
) -> tuple[list[Array], list[Primitive]]:
    base, h, r = np.asarray(spec.base, dtype=float), spec.height, spec.stem_radius
    points: list[Array] = [base + np.array([0.0, 0.0, r])]
    lean = rng.normal(0.0, 0.012 * h, 2)
    for i in range(1, _STEM_SEGMENTS + 1):
        f = i / _STEM_SEGMENTS
        wobble = rng.normal(0.0, 0.006 * h, 2)
        xy = base[:2] + lean * f + wobble
        points.append(np.array([xy[0], xy[1], base[2] + r + f * (h - 2 * r)]))
    parts: list[Primitive] = [
        _capsule(f"{prefix}/stem_{i}", a, b, r * (1.0 - 0.35 * i / _STEM_SEGMENTS), _BARK)
        for i, (a, b) in enumerate(itertools.pairwise(points))
    ]
    return points, parts


def _stem_at_height(stem: list[Array], z: float) -> Array:
    zs = np.array([p[2] for p in stem])
    f = float(np.clip((z - zs[0]) / (zs[-1] - zs[0]), 0.0, 1.0))
    return _along(stem, f)


def _branch(
    spec: PlantSpec, rng: np.random.Generator, stem: list[Array], k: int, phase: float
) -> tuple[list[Array], float]:
    """Polyline (attach, elbow, tip) and azimuth (rad) of branch `k`."""
    n, h = spec.n_branches, spec.height
    frac = 0.5 if n == 1 else k / (n - 1)
    z = spec.base[2] + h * (0.3 + 0.55 * frac + rng.uniform(-0.03, 0.03))
    attach = _stem_at_height(stem, z)
    azimuth = phase + GOLDEN_ANGLE * k + rng.uniform(-0.3, 0.3)
    elevation = rng.uniform(0.35, 0.75)
    length = h * (0.38 - 0.18 * frac) * rng.uniform(0.85, 1.05)
    elbow = attach + 0.5 * length * _direction(azimuth, elevation)
    bend = float(np.clip(elevation + rng.uniform(-0.3, 0.1), 0.05, 1.2))
    tip = elbow + 0.5 * length * _direction(azimuth, bend)
    return [attach, elbow, tip], azimuth


def _leaf(
    spec: PlantSpec, rng: np.random.Generator, name: str, attach: Array, azimuth: float, side: int
) -> Box:
    """A thin box leaf whose base (petiole end) sits at `attach`, pointing out from the branch."""
    scale = rng.uniform(0.75, 1.1)
    length, width = spec.leaf_length * scale, spec.leaf_width * scale
    yaw = azimuth + side * rng.uniform(0.3, 1.2)
    pitch = rng.uniform(-0.35, 0.65)  # positive: tip droops down
    roll = rng.uniform(-0.4, 0.4)
    R = rpy_to_matrix((roll, pitch, yaw))
    centre = attach + R @ np.array([length / 2 + 0.005, 0.0, 0.0])
    shade = _LEAF_SHADES[int(rng.integers(len(_LEAF_SHADES)))]
    return Box(
        name=name,
        position=(float(centre[0]), float(centre[1]), float(centre[2])),
        rpy=matrix_to_rpy(R),
        size=(length, width, LEAF_THICKNESS),
        material=Material(texture="leaf", color=shade, texture_scale=spec.leaf_length),
    )


def _lifted(prim: Primitive) -> Primitive:
    """Shift a part up just enough to keep it above the table top (z = 0)."""
    z = lowest_z(prim)
    if z >= 0.0:
        return prim
    return moved(prim, np.eye(3), np.array([0.0, 0.0, -z]), np.zeros(3))


def grow_plant(spec: PlantSpec, seed: int) -> tuple[list[Primitive], list[GoalObject]]:
    """Grow `spec` with `seed`: (static parts, fruits as goal objects), deterministic in both.

    Part names are `<plant>/stem_<i>`, `<plant>/branch_<k>_<segment>`, `<plant>/leaf_<k>_<j>`
    and `<plant>/stalk_<i>`; each fruit keeps its own name. Fruits hang from distinct branches in
    the lower half of the plant when there are enough of them.
    """
    rng = np.random.default_rng([seed, 0x9A17])
    prefix = spec.name[:40]
    stem, parts = _stem(spec, rng, prefix)
    phase = rng.uniform(0.0, 2.0 * math.pi)
    branches: list[list[Array]] = []
    for k in range(spec.n_branches):
        points, azimuth = _branch(spec, rng, stem, k, phase)
        branches.append(points)
        radius = spec.stem_radius * 0.45
        for s, (a, b) in enumerate(itertools.pairwise(points)):
            parts.append(_capsule(f"{prefix}/branch_{k}_{s}", a, b, radius * (1 - 0.2 * s), _BARK))
        n_leaves = spec.leaves_per_branch
        for j in range(n_leaves):
            f = float(np.clip(0.35 + 0.65 * (j + 0.5) / n_leaves + rng.uniform(-0.05, 0.05), 0, 1))
            side = 1 if j % 2 == 0 else -1
            parts.append(
                _leaf(spec, rng, f"{prefix}/leaf_{k}_{j}", _along(points, f), azimuth, side)
            )
    stalks, goals = _hang_fruits(spec, rng, branches, prefix)
    return [_lifted(p) for p in parts + stalks], goals


def _hang_fruits(
    spec: PlantSpec, rng: np.random.Generator, branches: list[list[Array]], prefix: str
) -> tuple[list[Primitive], list[GoalObject]]:
    """Hang each fruit on a stalk under a lower branch, 60-85 % of the way to its tip, trying
    other branches until it clears the fruits already hung by `_FRUIT_GAP`."""
    lower = range(min(spec.n_branches, max(len(spec.fruits), math.ceil(spec.n_branches / 2))))
    order = [int(i) for i in rng.permutation(list(lower))]
    placed: list[tuple[Array, float]] = []
    stalks: list[Primitive] = []
    goals: list[GoalObject] = []
    for i, fruit in enumerate(spec.fruits):
        best: tuple[float, Array, Array] | None = None
        for attempt in range(12):
            attach = _along(branches[order[(i + attempt) % len(order)]], rng.uniform(0.6, 0.85))
            drop = rng.uniform(0.01, 0.02) + fruit.radius
            centre = attach + np.array([*rng.uniform(-0.008, 0.008, 2), -drop])
            gaps = [float(np.linalg.norm(centre - c)) - r - fruit.radius for c, r in placed]
            gap = min(gaps, default=math.inf)
            if best is None or gap > best[0]:
                best = (gap, attach, centre)
            if gap >= _FRUIT_GAP:
                break
        assert best is not None
        _, attach, centre = best
        placed.append((centre, fruit.radius))
        top = centre + np.array([0.0, 0.0, fruit.radius])
        stalks.append(_capsule(f"{prefix}/stalk_{i}", attach, top, STALK_RADIUS, _BARK))
        sphere = Sphere(
            name=fruit.name,
            position=(float(centre[0]), float(centre[1]), float(centre[2])),
            radius=fruit.radius,
            material=Material(texture="fruit", color=fruit.color, texture_scale=0.1),
        )
        goals.append(
            GoalObject(
                name=fruit.name,
                category=fruit.category,
                colour=fruit.colour,
                phrases=fruit.phrases,
                shape=_lifted(sphere),
            )
        )
    return stalks, goals
