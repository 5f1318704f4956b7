"""Loading scene files (YAML or JSON) and built-in scenes into validated `Scene` models.

Every failure raises `SceneError` with a message a person can act on: the file, the field path
in the file (`objects[2].size`), what was expected and what was found. Nothing is returned
half-loaded: either the whole scene validates or the call raises.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from hyreach.errors import SceneError
from hyreach.scene.schema import Scene

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
SCENE_SUFFIXES = (".yaml", ".yml", ".json")
_TUPLE_LENGTH = re.compile(r"^Tuple should have (.*) after validation, not (\d+)$")
_JITTER_TARGET = re.compile(r"jitter target '([^']*)'")


def builtin_scene_names() -> list[str]:
    """Names of the built-in scenes (e.g. "open", "obstacle", "clutter", "holes"), sorted."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml"))


def builtin_scene_path(name: str) -> Path:
    """The file of built-in scene `name`; an unknown name raises `SceneError` listing them."""
    path = BUILTIN_DIR / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(builtin_scene_names())
        raise SceneError(f"unknown built-in scene {name!r}; built-in scenes are: {known}")
    return path


def load_scene(ref: Scene | str | Path) -> Scene:
    """A validated scene from `ref`: a `Scene` (returned as is), a built-in name ("open"), or
    the path of a .yaml/.yml/.json file. Raises `SceneError` naming the file, the field path
    and what was expected."""
    if isinstance(ref, Scene):
        return ref
    if isinstance(ref, str) and not looks_like_path(ref):
        return _load_file(builtin_scene_path(ref))
    if isinstance(ref, str | Path):
        return _load_file(Path(ref))
    kind = type(ref).__name__
    raise SceneError(f"a scene is a Scene, a built-in name or a file path, got {kind}")


def parse_scene(data: Any, source: str = "<scene>") -> Scene:
    """Validate already-parsed scene data (a mapping); `source` names it in error messages."""
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise SceneError(f"{source}: a scene must be a mapping of fields at the top, got {kind}")
    try:
        return Scene.model_validate(data)
    except ValidationError as err:
        lines = _describe_all(err.errors(), data)
        count = f"{len(lines)} problems" if len(lines) > 1 else "1 problem"
        raise SceneError(f"{source}: invalid scene ({count}):\n  " + "\n  ".join(lines)) from None


def looks_like_path(ref: str) -> bool:
    """Whether `ref` names a scene file (a suffix, a directory part, a leading dot) rather
    than a scene by name."""
    return ref.endswith(SCENE_SUFFIXES) or "/" in ref or "\\" in ref or ref.startswith(".")


def _load_file(path: Path) -> Scene:
    if path.suffix.lower() not in SCENE_SUFFIXES:
        raise SceneError(f"{path}: a scene file must end in .yaml, .yml or .json")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: scene file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"{path}: cannot read scene file: {err}") from None
    return parse_scene(_parse_text(text, path), str(path))


def _parse_text(text: str, path: Path) -> Any:
    if path.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as err:
            raise SceneError(
                f"{path}: line {err.lineno}, column {err.colno}: invalid JSON: {err.msg}"
            ) from None
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = " ".join(s for s in (err.context, err.problem) if s)
        raise SceneError(f"{path}: {where}invalid YAML: {what}") from None
    except yaml.YAMLError as err:
        raise SceneError(f"{path}: invalid YAML: {err}") from None


def _field_path(loc: tuple[int | str, ...], data: Any, missing: bool) -> str:
    """Render a pydantic error location as the path in the file, `objects[2].size`, dropping
    the union tags and validator names pydantic inserts (they are not keys of the data)."""
    out = ""
    node = data
    for i, key in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(key, int) and isinstance(node, list | tuple):
            out += f"[{key}]"
            node = node[key] if 0 <= key < len(node) else None
        elif isinstance(node, dict) and key in node:
            out += f".{key}" if out else str(key)
            node = node[key]
        elif last and missing:
            out += f".{key}" if out else str(key)
    return out


def _describe_all(errors: list[Any], data: Any) -> list[str]:
    """One line per problem; the missing items of one too-short list become a single line."""
    lines: list[str] = []
    short: dict[tuple[Any, ...], list[int]] = {}
    for e in errors:
        loc = tuple(e["loc"])
        if e["type"] == "missing" and loc and isinstance(loc[-1], int):
            short.setdefault(loc[:-1], []).append(loc[-1])
            continue
        lines.append(_describe(e, data))
    for loc, missing in short.items():
        path = _field_path(loc, data, missing=True)
        got = min(missing)
        lines.append(f"{path}: expected {max(missing) + 1} values (got {got})")
    return lines


def _describe(error: Any, data: Any) -> str:
    """One line per pydantic error: `path: expected ... (got ...)`."""
    missing = error["type"] == "missing"
    path = _field_path(tuple(error["loc"]), data, missing)
    msg = str(error["msg"])
    msg = msg.removeprefix("Value error, ").replace("Input should be", "expected")
    msg = _TUPLE_LENGTH.sub(r"expected \1 (got \2)", msg)
    if missing:
        msg = "required field is missing"
    elif error["type"] == "extra_forbidden":
        msg = "unknown field (not part of the scene format)"
    elif error["type"] in ("union_tag_invalid", "union_tag_not_found"):
        path = f"{path}.type" if path else "type"
        tag = (error.get("ctx") or {}).get("tag")
        found = f" (got {tag!r})" if tag is not None else " (no 'type' given)"
        msg = f"expected 'type' to be one of: {_tags(error)}{found}"
    if not path:
        path, msg = _locate_scene_level(msg, data)
    got = error.get("input")
    shown = "" if missing or isinstance(got, dict | list) else f" (got {_short(got)})"
    return f"{path}: {msg}{shown}"


def _locate_scene_level(msg: str, data: dict[str, Any]) -> tuple[str, str]:
    """A path for the scene-wide checks (unique names, a goal exists, jitter targets)."""
    named = _named_paths(data)
    match = _JITTER_TARGET.search(msg)
    jitter = (data.get("randomization") or {}).get("jitter") or []
    if match and isinstance(jitter, list):
        for i, j in enumerate(jitter):
            if isinstance(j, dict) and j.get("target") == match.group(1):
                known = ", ".join(repr(n) for n in dict.fromkeys(named.values()))
                where = f"randomization.jitter[{i}].target"
                expected = f"expected the name of an object, goal, the plant or a fruit: {known}"
                return where, f"{expected} (got {match.group(1)!r})"
    if msg.startswith("object and goal names"):
        seen: dict[str, list[str]] = {}
        for path, name in named.items():
            seen.setdefault(name, []).append(path)
        repeated = [paths for paths in seen.values() if len(paths) > 1]
        if repeated:
            return " and ".join(repeated[0]), msg
        return "names", msg
    if msg.startswith("a scene needs"):
        return "goals", msg
    return "(scene)", msg


def _named_paths(data: dict[str, Any]) -> dict[str, str]:
    """`{"objects[0].name": "table", ...}` for every named thing in raw scene data."""
    out: dict[str, str] = {}
    for key in ("objects", "goals"):
        items = data.get(key)
        for i, item in enumerate(items if isinstance(items, list) else []):
            if isinstance(item, dict) and isinstance(item.get("name"), str):
                out[f"{key}[{i}].name"] = item["name"]
    plant = data.get("plant")
    if isinstance(plant, dict):
        out["plant.name"] = str(plant.get("name", "plant"))
        fruits = plant.get("fruits")
        for i, fruit in enumerate(fruits if isinstance(fruits, list) else []):
            if isinstance(fruit, dict) and isinstance(fruit.get("name"), str):
                out[f"plant.fruits[{i}].name"] = fruit["name"]
    return out


def _tags(error: Any) -> str:
    ctx = error.get("ctx") or {}
    tags = str(ctx.get("expected_tags", "box, cylinder, sphere, capsule"))
    return tags.replace("'", "")


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
