"""Scenes as data: loading scene files and built-ins, and instantiating one trial's geometry."""

from sim_backend.scenes.instance import SceneInstance, instantiate
from sim_backend.scenes.loader import (
    BUILTIN_DIR,
    builtin_scene_names,
    builtin_scene_path,
    load_scene,
    parse_scene,
)

__all__ = [
    "BUILTIN_DIR",
    "SceneInstance",
    "builtin_scene_names",
    "builtin_scene_path",
    "instantiate",
    "load_scene",
    "parse_scene",
]
