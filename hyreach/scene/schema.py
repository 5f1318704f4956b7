"""The scene file format (YAML or JSON), as pydantic models.

World frame: z up, metres, the arm base at the origin, the table top at z = 0. Angles in
radians. Colours are RGB in 0..1. A scene lists static primitives, named goal objects (the
things an operator may ask for), an optional procedural plant, per-trial randomisation ranges
and the arm's home actuation (6 joint angles rad, 3 pressures kPa).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec3 = tuple[float, float, float]
RGB = tuple[
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
]
PositiveLength = Annotated[float, Field(gt=0, le=5.0)]
TextureKind = Literal[
    "plain", "wood", "wall", "leaf", "fruit", "metal", "bark", "fabric", "checker"
]

SCHEMA_VERSION = 1


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Material(_Model):
    """Surface appearance: a procedural texture kind tinted by `color`, repeated every
    `texture_scale` metres."""

    texture: TextureKind = "plain"
    color: RGB = (0.7, 0.7, 0.7)
    texture_scale: PositiveLength = 0.25


class _Shape(_Model):
    name: str = Field(min_length=1, max_length=64)
    position: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    material: Material = Field(default_factory=Material)


class Box(_Shape):
    """Axis-aligned (before `rpy`) box with full extents `size` (m)."""

    type: Literal["box"] = "box"
    size: tuple[PositiveLength, PositiveLength, PositiveLength]


class Cylinder(_Shape):
    """Cylinder along its local z axis, `length` (m) end to end."""

    type: Literal["cylinder"] = "cylinder"
    radius: PositiveLength
    length: PositiveLength


class Sphere(_Shape):
    type: Literal["sphere"] = "sphere"
    radius: PositiveLength


class Capsule(_Shape):
    """Capsule along its local z axis; `length` (m) is the cylindrical part, caps excluded."""

    type: Literal["capsule"] = "capsule"
    radius: PositiveLength
    length: PositiveLength


Primitive = Annotated[Box | Cylinder | Sphere | Capsule, Field(discriminator="type")]


class GoalObject(_Model):
    """Something an operator can ask for: `name` ("red apple"), `category` ("apple"),
    `colour` ("red"), extra `phrases` that refer to it, and its geometry `shape` (whose own
    `name` must equal `name`)."""

    name: str = Field(min_length=1, max_length=64)
    category: str = Field(min_length=1)
    colour: str = Field(min_length=1)
    phrases: tuple[str, ...] = ()
    shape: Primitive

    @model_validator(mode="after")
    def _named(self) -> GoalObject:
        if self.shape.name != self.name:
            raise ValueError(
                f"shape.name {self.shape.name!r} must equal the goal name {self.name!r}"
            )
        return self


class Fruit(_Model):
    """A fruit the procedural plant hangs from a branch; it becomes a goal object."""

    name: str = Field(min_length=1, max_length=64)
    category: str = Field(min_length=1)
    colour: str = Field(min_length=1)
    color: RGB
    radius: PositiveLength = 0.03
    phrases: tuple[str, ...] = ()


class PlantSpec(_Model):
    """A procedural plant grown from `seed`: a stem, `n_branches` branches, `leaves_per_branch`
    leaves each, and the listed fruits hung among the leaves."""

    name: str = "plant"
    base: Vec3
    height: PositiveLength = 0.45
    stem_radius: PositiveLength = 0.012
    n_branches: int = Field(6, ge=1, le=40)
    leaves_per_branch: int = Field(5, ge=0, le=40)
    leaf_length: PositiveLength = 0.09
    leaf_width: PositiveLength = 0.05
    fruits: tuple[Fruit, ...] = ()
    seed: int = 0


class Jitter(_Model):
    """Uniform per-trial perturbation of one named object (a primitive, goal or the plant):
    position offsets in [-xyz, +xyz] (m) and a yaw offset in [-yaw, +yaw] (rad)."""

    target: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = Field(0.0, ge=0)


class Randomization(_Model):
    """How a trial instance differs from the file: jittered objects and, if `reseed_plant`,
    a new plant grown from the trial seed."""

    jitter: tuple[Jitter, ...] = ()
    reseed_plant: bool = True


class Lighting(_Model):
    """Renderer lighting: a directional light from `direction` (towards the light) with the
    TinyRenderer's ambient/diffuse/specular coefficients; shadows on by default."""

    direction: Vec3 = (0.6, 0.4, 1.0)
    color: RGB = (1.0, 1.0, 1.0)
    ambient: float = Field(0.45, ge=0, le=1)
    diffuse: float = Field(0.55, ge=0, le=1)
    specular: float = Field(0.05, ge=0, le=1)
    shadows: bool = True


class Scene(_Model):
    """A scene file."""

    schema_version: Literal[1] = 1
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    description: str = ""
    objects: tuple[Primitive, ...] = ()
    goals: tuple[GoalObject, ...] = ()
    plant: PlantSpec | None = None
    randomization: Randomization = Field(default_factory=Randomization)
    lighting: Lighting = Field(default_factory=Lighting)
    home: tuple[float, float, float, float, float, float, float, float, float]

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        names = [o.name for o in self.objects] + [g.name for g in self.goals]
        if self.plant is not None:
            names += [self.plant.name] + [f.name for f in self.plant.fruits]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"object and goal names must be unique, repeated: {', '.join(dup)}")
        if not self.goals and not (self.plant and self.plant.fruits):
            raise ValueError("a scene needs at least one goal object (goals or plant.fruits)")
        known = set(names)
        for j in self.randomization.jitter:
            if j.target not in known:
                raise ValueError(f"randomization.jitter target {j.target!r} names no object")
        return self
