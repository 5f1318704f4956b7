"""One trial's concrete scene: the file's objects jittered by the trial seed and the plant grown.

World frame: z up, metres, arm base at the origin, table top at z = 0. A jitter moves its target
by a uniform offset in [-xyz, +xyz] and turns it by a uniform yaw in [-yaw, +yaw] about the
vertical axis through its own centre (for the plant: through `plant.base`, carrying every part
and fruit with it). The offsets are drawn from `np.random.default_rng(seed)` in the order the
jitters appear in the file, four numbers (dx, dy, dz, dyaw) per jitter, whatever its ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.scene.schema import GoalObject, Primitive, Scene
from hyreach.se3 import Array, rot_z
from sim_backend.plant import grow_plant, moved

_Offset = tuple[Array, float]  # translation (3,) m, yaw rad


@dataclass(frozen=True)
class SceneInstance:
    """A scene as one trial sees it: `obstacles` are all static primitives (table, walls,
    obstacles, plant parts other than fruits) and `goals` all goal objects (the file's and the
    plant's fruits), every pose concrete, in the world frame."""

    scene: Scene
    seed: int
    obstacles: tuple[Primitive, ...]
    goals: tuple[GoalObject, ...]

    def goal(self, name: str) -> GoalObject:
        """The goal object called `name`; KeyError listing the goal names otherwise."""
        for g in self.goals:
            if g.name == name:
                return g
        raise KeyError(f"no goal {name!r} in scene {self.scene.name!r}; goals: {self.goal_names}")

    @property
    def goal_names(self) -> list[str]:
        return [g.name for g in self.goals]

    def goal_positions(self) -> dict[str, Array]:
        """Centre (3,) m of every goal object, by name."""
        return {g.name: np.asarray(g.shape.position, dtype=float) for g in self.goals}


def _sample_offsets(scene: Scene, seed: int) -> dict[str, _Offset]:
    """Per target, the summed offsets of its jitters (several jitters on one target add up)."""
    rng = np.random.default_rng(seed)
    out: dict[str, _Offset] = {}
    for j in scene.randomization.jitter:
        xyz = np.asarray(j.xyz, dtype=float)
        draw = rng.uniform(-1.0, 1.0, 4)
        t = draw[:3] * xyz
        yaw = float(draw[3] * j.yaw)
        t0, yaw0 = out.get(j.target, (np.zeros(3), 0.0))
        out[j.target] = (t0 + t, yaw0 + yaw)
    return out


def _rotation(yaw: float) -> Array:
    return np.eye(3) if yaw == 0.0 else rot_z(yaw)


def _apply(prim: Primitive, offset: _Offset | None, pivot: Array | None = None) -> Primitive:
    """`prim` turned about the vertical through `pivot` (default: its centre) and shifted."""
    if offset is None:
        return prim
    t, yaw = offset
    centre = np.asarray(prim.position, dtype=float) if pivot is None else pivot
    return moved(prim, _rotation(yaw), t, centre)


def _apply_goal(goal: GoalObject, offset: _Offset | None, pivot: Array | None = None) -> GoalObject:
    if offset is None:
        return goal
    return goal.model_copy(update={"shape": _apply(goal.shape, offset, pivot)})


def instantiate(scene: Scene, seed: int) -> SceneInstance:
    """The trial instance of `scene` for `seed` (a non-negative int): jitter applied, the plant
    grown (from `seed` if `randomization.reseed_plant`, else from `plant.seed`). With all
    jitter ranges zero, every pose equals the file's exactly."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    offsets = _sample_offsets(scene, seed)
    obstacles = [_apply(o, offsets.get(o.name)) for o in scene.objects]
    goals = [_apply_goal(g, offsets.get(g.name)) for g in scene.goals]
    if scene.plant is not None:
        plant = scene.plant
        parts, fruits = grow_plant(plant, seed if scene.randomization.reseed_plant else plant.seed)
        base = np.asarray(plant.base, dtype=float)
        whole = offsets.get(plant.name)
        obstacles += [_apply(p, whole, base) for p in parts]
        for fruit in fruits:
            fruit = _apply_goal(fruit, whole, base)
            goals.append(_apply_goal(fruit, offsets.get(fruit.name)))
    return SceneInstance(scene=scene, seed=seed, obstacles=tuple(obstacles), goals=tuple(goals))
