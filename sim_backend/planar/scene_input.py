"""Turning a scene reference into the geometry the planar backend needs.

Scene names and paths, randomisation and the procedural plant come from `sim_backend.scenes`
(`load_scene`, `instantiate`), imported lazily. A `Scene` object without a plant can also be
used without that package: its nominal objects and goals are taken as they are.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hyreach.errors import SceneError
from hyreach.scene.schema import Primitive, Scene
from hyreach.se3 import Array


@dataclass(frozen=True)
class SceneGeometry:
    """One trial's scene: `home` (9,) actuation, static `obstacles` and the goal objects'
    primitives by name (`goals`)."""

    scene: Scene
    home: Array
    obstacles: tuple[Primitive, ...]
    goals: dict[str, Primitive]


def _goal_shapes(goals: Iterable[Any] | Mapping[str, Any]) -> dict[str, Primitive]:
    items: Iterable[Any] = goals.values() if isinstance(goals, Mapping) else goals
    out: dict[str, Primitive] = {}
    for g in items:
        shape: Primitive = getattr(g, "shape", g)  # a GoalObject or already its primitive
        out[shape.name] = shape
    return out


def scene_geometry(ref: Scene | str | Path, seed: int) -> SceneGeometry:
    """Resolve `ref` (a `Scene`, a built-in name or a file path) and instantiate it with
    `seed`. Raises `SceneError` when that needs `sim_backend.scenes` and it is unavailable."""
    if isinstance(ref, Scene):
        scene = ref
    elif isinstance(ref, str | Path):
        try:
            from sim_backend.scenes import load_scene
        except ImportError as exc:
            raise SceneError(
                f"loading scene {str(ref)!r} by name or path needs sim_backend.scenes "
                f"({exc}); pass a hyreach.scene.schema.Scene instead"
            ) from exc
        scene = load_scene(ref)
    else:
        raise SceneError(f"scene must be a Scene, a name or a path, got {type(ref).__name__}")
    try:
        from sim_backend.scenes import instantiate
    except ImportError as exc:
        if scene.plant is not None:
            raise SceneError(
                f"scene {scene.name!r} has a procedural plant, which needs sim_backend.scenes "
                f"({exc})"
            ) from exc
        goals = {g.name: g.shape for g in scene.goals}
        return SceneGeometry(scene, np.asarray(scene.home, float), tuple(scene.objects), goals)
    inst = instantiate(scene, seed)
    home_ref = getattr(inst, "home", None)
    home = np.asarray(scene.home if home_ref is None else home_ref, dtype=float)
    return SceneGeometry(scene, home, tuple(inst.obstacles), _goal_shapes(inst.goals))
