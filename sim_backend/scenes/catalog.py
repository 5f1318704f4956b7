"""Scene names, as an arm node resolves them: the files of its scenes directories (each named
by its stem: `my_scene` for `my_scene.yaml`; the first directory holding a name wins, and a
directory's file wins over a built-in of that name), then the built-in scenes. A name is
`[A-Za-z0-9_-]{1,64}` (what `ReachRequest.scene` carries), never a path.

`stage_scene_files` copies scene files into a directory an arm node serves, under names that
never shadow a built-in; `service_scenes` does so for `hyreach serve --scene FILE` and
`hyreach eval --scenes FILE,...`, which send the names."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hyreach.errors import SceneError
from hyreach.scene.schema import Scene
from sim_backend.scenes.loader import (
    SCENE_SUFFIXES,
    builtin_scene_names,
    builtin_scene_path,
    load_scene,
    looks_like_path,
)

SCENES_DIR_ENV = "HYREACH_SCENES_DIR"  # directories, separated as in PATH (os.pathsep)
SCENE_NAME = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]+")


def scenes_dirs_from_env() -> tuple[Path, ...]:
    """The directories `HYREACH_SCENES_DIR` names (none when unset)."""
    raw = os.environ.get(SCENES_DIR_ENV, "")
    return tuple(Path(p) for p in raw.split(os.pathsep) if p)


def one_line(exc: Exception | str) -> str:
    """A (multi-line) scene error's message on one line."""
    out = ""
    for part in (ln.strip() for ln in str(exc).splitlines()):
        if part:
            out += part if not out else (" " if out.endswith(":") else "; ") + part
    return out


@dataclass(frozen=True)
class SceneCatalog:
    """The scenes an arm node serves by name: the files in `dirs`, then the built-ins."""

    dirs: tuple[Path, ...] = ()

    def __post_init__(self) -> None:
        for d in self.dirs:
            if not d.is_dir():
                raise SceneError(f"scenes directory {d}: not a directory")

    def files(self) -> dict[str, list[Path]]:
        """Name -> its files in the first directory that has it (more than one: ambiguous)."""
        out: dict[str, list[Path]] = {}
        for d in self.dirs:
            here: dict[str, list[Path]] = {}
            try:
                entries = sorted(d.iterdir())
            except OSError:
                continue  # a directory gone since: its scenes are gone too
            for p in entries:
                if p.suffix.lower() in SCENE_SUFFIXES and SCENE_NAME.match(p.stem) and p.is_file():
                    here.setdefault(p.stem, []).append(p)
            for name, paths in here.items():
                out.setdefault(name, paths)
        return out

    def names(self) -> list[str]:
        """Every name this catalog resolves, sorted."""
        return sorted(set(self.files()) | set(builtin_scene_names()))

    def path(self, name: str) -> Path:
        """The file of scene `name`; an unknown name raises `SceneError` listing the names."""
        if not SCENE_NAME.match(name):
            raise SceneError(f"{name!r} is not a scene name ([A-Za-z0-9_-], 1 to 64 characters)")
        files = self.files()
        found = files.get(name)
        if found is not None and len(found) > 1:
            shown = ", ".join(p.name for p in found)
            raise SceneError(f"scene {name!r} is ambiguous in {found[0].parent}: {shown}")
        if found is not None:
            return found[0]
        if name in builtin_scene_names():
            return builtin_scene_path(name)
        if self.dirs:
            where = ", ".join(str(d) for d in self.dirs)
            mine = f"in the scenes directory {where}: {', '.join(sorted(files)) or 'none'}"
        else:
            mine = f"no scenes directory is set (--scenes-dir, {SCENES_DIR_ENV})"
        raise SceneError(
            f"unknown scene {name!r}; built-in scenes: {', '.join(builtin_scene_names())}; {mine}"
        )

    def resolve(self, ref: Scene | str | Path) -> Scene | Path:
        """A name becomes its file; a path or a `Scene` is returned as it is."""
        if isinstance(ref, str) and not looks_like_path(ref):
            return self.path(ref)
        return Path(ref) if isinstance(ref, str) else ref

    def load(self, ref: Scene | str | Path) -> Scene:
        """The validated scene `ref` names; any problem raises `SceneError` on one line."""
        try:
            return load_scene(self.resolve(ref))
        except SceneError as exc:
            raise SceneError(one_line(exc)) from None


def _free_name(stem: str, taken: set[str]) -> str:
    base = _UNSAFE.sub("_", stem).strip("_-")[:56] or "scene"
    name, n = base, 1
    while name in taken:
        n += 1
        name = f"{base}-{n}"
    return name


def stage_scene_files(files: Sequence[str | Path], dest: Path) -> dict[Path, str]:
    """Validate every scene file, then copy each into `dest` (emptied of scene files first)
    under a scene name: its stem made safe, suffixed -2, -3, ... where a built-in or another
    file has it. Returns file (resolved) -> name. A bad file raises `SceneError` on one line,
    naming the file and the field, before anything is copied."""
    paths = list(dict.fromkeys(Path(f).expanduser().resolve() for f in files))
    for p in paths:
        try:
            load_scene(p)
        except SceneError as exc:
            raise SceneError(one_line(exc)) from None
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.iterdir():
        if old.suffix.lower() in SCENE_SUFFIXES and old.is_file():
            old.unlink()
    taken = set(builtin_scene_names())
    out: dict[Path, str] = {}
    for p in paths:
        name = _free_name(p.stem, taken)
        taken.add(name)
        shutil.copyfile(p, dest / f"{name}{p.suffix.lower()}")
        out[p] = name
    return out


def service_scenes(
    refs: Sequence[str], dirs: Sequence[Path], staging: Path
) -> tuple[list[str], SceneCatalog]:
    """The scene names to send for `refs` (scene names, or scene files, which are staged into
    `staging`) and the catalog the arm nodes serving them need: `staging` when a file was
    given, then `dirs`. Each scene is loaded here once: a bad one raises `SceneError` on one
    line before any process starts."""
    files = [r for r in refs if looks_like_path(r)]
    staged = stage_scene_files(files, staging) if files else {}
    catalog = SceneCatalog(((staging.resolve(),) if files else ()) + tuple(dirs))
    names = [staged[Path(r).expanduser().resolve()] if looks_like_path(r) else r for r in refs]
    for name in dict.fromkeys(names):
        catalog.load(name)
    return names, catalog
