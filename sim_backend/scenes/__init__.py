"""Scenes as data: loading scene files and built-ins, resolving scene names (built-ins and
scenes directories), and instantiating one trial's geometry."""

from sim_backend.scenes.catalog import (
    SCENES_DIR_ENV,
    SceneCatalog,
    scenes_dirs_from_env,
    service_scenes,
    stage_scene_files,
)
from sim_backend.scenes.instance import SceneInstance, instantiate
from sim_backend.scenes.loader import (
    BUILTIN_DIR,
    builtin_scene_names,
    builtin_scene_path,
    load_scene,
    looks_like_path,
    parse_scene,
)

__all__ = [
    "BUILTIN_DIR",
    "SCENES_DIR_ENV",
    "SceneCatalog",
    "SceneInstance",
    "builtin_scene_names",
    "builtin_scene_path",
    "instantiate",
    "load_scene",
    "looks_like_path",
    "parse_scene",
    "scenes_dirs_from_env",
    "service_scenes",
    "stage_scene_files",
]
