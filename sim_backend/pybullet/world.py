"""Building a scene instance in a PyBullet world: static textured bodies for every primitive."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hyreach.scene.schema import Box, Capsule, Cylinder, Primitive, Sphere
from sim_backend.pybullet.meshes import mesh_file
from sim_backend.textures import texture_file


@dataclass
class WorldBodies:
    """Body ids of the loaded scene: `names` maps every static body to its object name and
    `goals` maps goal names to their body ids."""

    names: dict[int, str] = field(default_factory=dict)
    goals: dict[str, int] = field(default_factory=dict)


def _collision_shape(pb: Any, prim: Primitive) -> int:
    if isinstance(prim, Box):
        return pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in prim.size])
    if isinstance(prim, Cylinder):
        return pb.createCollisionShape(pb.GEOM_CYLINDER, radius=prim.radius, height=prim.length)
    if isinstance(prim, Sphere):
        return pb.createCollisionShape(pb.GEOM_SPHERE, radius=prim.radius)
    if isinstance(prim, Capsule):
        return pb.createCollisionShape(pb.GEOM_CAPSULE, radius=prim.radius, height=prim.length)
    raise TypeError(f"unknown primitive {type(prim).__name__}")


class TextureCache:
    """Loads each texture PNG into the PyBullet client once."""

    def __init__(self, pb: Any, cache_dir: Path) -> None:
        self._pb = pb
        self._dir = cache_dir
        self._ids: dict[Path, int] = {}

    def texture_id(self, prim: Primitive, seed: int) -> int:
        path = texture_file(prim.material, self._dir, seed=seed)
        if path not in self._ids:
            self._ids[path] = self._pb.loadTexture(str(path))
        return self._ids[path]


def add_primitive(
    pb: Any, prim: Primitive, cache_dir: Path, textures: TextureCache, seed: int
) -> int:
    """Create one static, textured body for `prim` and return its id."""
    mesh = mesh_file(prim, prim.material.texture_scale, cache_dir)
    visual = pb.createVisualShape(pb.GEOM_MESH, fileName=str(mesh), rgbaColor=[1, 1, 1, 1])
    body = pb.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=_collision_shape(pb, prim),
        baseVisualShapeIndex=visual,
        basePosition=list(prim.position),
        baseOrientation=pb.getQuaternionFromEuler(list(prim.rpy)),
    )
    pb.changeVisualShape(
        body, -1, textureUniqueId=textures.texture_id(prim, seed), rgbaColor=[1, 1, 1, 1]
    )
    return int(body)


def build_world(
    pb: Any,
    obstacles: tuple[Primitive, ...],
    goals: dict[str, Primitive],
    cache_dir: Path,
    seed: int,
) -> WorldBodies:
    """Add all obstacles and goal objects; texture seeds derive from `seed` and each object."""
    textures = TextureCache(pb, cache_dir)
    bodies = WorldBodies()
    for i, prim in enumerate(obstacles):
        bodies.names[add_primitive(pb, prim, cache_dir, textures, seed * 1000 + i % 7)] = prim.name
    for j, (name, prim) in enumerate(goals.items()):
        body = add_primitive(pb, prim, cache_dir, textures, seed * 1000 + 500 + j)
        bodies.names[body] = name
        bodies.goals[name] = body
    return bodies


def primitive_position(pb: Any, body: int) -> np.ndarray:
    """World position (3,) m of a body's base."""
    return np.asarray(pb.getBasePositionAndOrientation(body)[0], dtype=float)
