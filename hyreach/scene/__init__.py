"""Scene schema (pure data)."""

from hyreach.scene.schema import (
    SCHEMA_VERSION,
    Box,
    Capsule,
    Cylinder,
    Fruit,
    GoalObject,
    Jitter,
    Lighting,
    Material,
    PlantSpec,
    Primitive,
    Randomization,
    Scene,
    Sphere,
)

__all__ = [
    "SCHEMA_VERSION",
    "Box",
    "Capsule",
    "Cylinder",
    "Fruit",
    "GoalObject",
    "Jitter",
    "Lighting",
    "Material",
    "PlantSpec",
    "Primitive",
    "Randomization",
    "Scene",
    "Sphere",
]
