"""Loading scene files and built-ins; every bad file names the file, field path and expectation."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest
import yaml

from hyreach.errors import ConfigError, HyReachError, SceneError
from hyreach.scene.schema import Scene
from sim_backend.scenes import builtin_scene_names, builtin_scene_path, load_scene, parse_scene
from sim_backend.scenes.schema_doc import json_schema_text, write_json_schema

REPO = Path(__file__).resolve().parents[3]
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)
GOOD = """\
name: t
home: [0, 0, 0, 0, 0, 0, 0, 0, 0]
objects:
  - {type: box, name: a, position: [0.6, 0, 0.1], size: [0.1, 0.1, 0.1]}
  - {type: sphere, name: b, position: [0.6, 0.1, 0.1], radius: 0.05}
  - {type: box, name: c, position: [0.6, 0.2, 0.1], size: [0.1, 0.1, 0.1]}
goals:
  - {name: g, category: cat, colour: red,
     shape: {type: sphere, name: g, position: [0.7, 0, 0.1], radius: 0.03}}
randomization:
  jitter:
    - {target: g, xyz: [0.01, 0.01, 0]}
"""


def _write(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _error(ref: object) -> str:
    """The message of the SceneError `load_scene(ref)` raises; it must return nothing."""
    result = None
    with pytest.raises(SceneError) as info:
        result = load_scene(ref)  # type: ignore[arg-type]
    assert result is None
    return str(info.value)


def test_builtin_names() -> None:
    assert builtin_scene_names() == ["clutter", "holes", "obstacle", "open"]


@pytest.mark.parametrize("name", ["open", "obstacle", "clutter", "holes"])
def test_builtins_load(name: str) -> None:
    scene = load_scene(name)
    assert isinstance(scene, Scene)
    assert scene.name == name
    assert scene.home == HOME
    assert scene.description
    assert load_scene(builtin_scene_path(name)) == scene
    assert load_scene(str(builtin_scene_path(name))) == scene
    kinds = {o.material.texture for o in scene.objects} | {
        g.shape.material.texture for g in scene.goals
    }
    assert {"wood", "wall"} <= kinds
    assert scene.randomization.jitter, "every built-in scene is randomised"
    assert "table" in {o.name for o in scene.objects}


def test_scene_passes_through() -> None:
    scene = load_scene("open")
    assert load_scene(scene) is scene


def test_good_file_and_json_equivalent(tmp_path: Path) -> None:
    scene = load_scene(_write(tmp_path, GOOD))
    assert [o.name for o in scene.objects] == ["a", "b", "c"]
    js = tmp_path / "scene.json"
    js.write_text(json.dumps(yaml.safe_load(GOOD)), encoding="utf-8")
    assert load_scene(js) == scene
    yml = _write(tmp_path, GOOD, "scene.yml")
    assert load_scene(yml) == scene


def test_unknown_builtin_lists_names() -> None:
    msg = _error("opne")
    assert "'opne'" in msg
    for name in builtin_scene_names():
        assert name in msg


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.yaml"
    msg = _error(path)
    assert str(path) in msg and "not found" in msg


def test_wrong_suffix(tmp_path: Path) -> None:
    path = _write(tmp_path, GOOD, "scene.txt")
    msg = _error(path)
    assert str(path) in msg and ".yaml" in msg


def test_bad_yaml_syntax_names_line(tmp_path: Path) -> None:
    path = _write(tmp_path, "name: t\nhome: [0, 0, 0\nobjects: []\n")
    msg = _error(path)
    assert str(path) in msg and "line 3" in msg and "YAML" in msg


def test_bad_json_syntax_names_line(tmp_path: Path) -> None:
    path = _write(tmp_path, '{"name": "t",\n "home": [1, 2,}\n', "scene.json")
    msg = _error(path)
    assert str(path) in msg and "line 2" in msg and "JSON" in msg


@pytest.mark.parametrize("text", ["", "- 1\n- 2\n", "just words\n"])
def test_top_level_must_be_a_mapping(tmp_path: Path, text: str) -> None:
    msg = _error(_write(tmp_path, text))
    assert "mapping" in msg


@pytest.mark.parametrize(
    ("old", "new", "path", "expected"),
    [
        ("position: [0.6, 0.1, 0.1]", "position: [0.6, left, 0.1]", "objects[1].position[1]",
         "valid number"),
        ("size: [0.1, 0.1, 0.1]}\ngoals", "size: [0.1, -0.1, 0.1]}\ngoals", "objects[2].size[1]",
         "greater than 0"),
        ("type: sphere, name: b", "type: cone, name: b", "objects[1].type",
         "box, cylinder, sphere, capsule (got 'cone')"),
        ("{type: sphere, name: b", "{name: b", "objects[1].type", "no 'type' given"),
        ("radius: 0.05}", "radius: 0.05, colour: red}", "objects[1].colour", "unknown field"),
        ("target: g", "target: ghost", "randomization.jitter[0].target", "'ghost'"),
        ("name: c,", "name: a,", "objects[0].name and objects[2].name", "unique"),
        ("name: c,", "name: g,", "objects[2].name and goals[0].name", "unique"),
        ("home: [0, 0, 0, 0, 0, 0, 0, 0, 0]\n", "", "home", "required field is missing"),
        ("home: [0, 0, 0, 0, 0, 0, 0, 0, 0]", "home: [0, 0, 0]", "home",
         "expected 9 values (got 3)"),
        ("home: [0, 0, 0, 0, 0, 0, 0, 0, 0]", "home: [0, 0, 0, 0, 0, 0, 0, 0, 0, 1]", "home",
         "at most 9 items (got 10)"),
        ("colour: red,", "colour: red, extra: 1,", "goals[0].extra", "unknown field"),
        ("xyz: [0.01, 0.01, 0]", "xyz: [0.01, 0.01, 0], yaw: -1", "randomization.jitter[0].yaw",
         "greater than or equal to 0"),
        ("radius: 0.05}", "radius: 0.05, material: {texture: marble}}",
         "objects[1].material.texture", "expected 'plain', 'wood'"),
        ("radius: 0.05}", "radius: 0.05, material: {color: [1.5, 0, 0]}}",
         "objects[1].material.color[0]", "less than or equal to 1 (got 1.5)"),
        ("shape: {type: sphere, name: g,", "shape: {type: sphere, name: h,", "goals[0]",
         "must equal the goal name"),
        ("name: t\n", "name: 'bad name!'\n", "name", "pattern"),
    ],
)  # fmt: skip
def test_bad_field_names_file_path_and_expectation(
    tmp_path: Path, old: str, new: str, path: str, expected: str
) -> None:
    assert old in GOOD
    file = _write(tmp_path, GOOD.replace(old, new, 1))
    msg = _error(file)
    assert msg.startswith(f"{file}: invalid scene")
    line = next((ln for ln in msg.splitlines() if ln.strip().startswith(f"{path}:")), None)
    assert line is not None, msg
    assert expected in line, msg


def test_several_problems_all_reported(tmp_path: Path) -> None:
    text = GOOD.replace("radius: 0.05", "radius: -1").replace("[0.6, 0.2, 0.1]", "[0.6, 0.2]")
    msg = _error(_write(tmp_path, text))
    assert "2 problems" in msg
    assert re.search(r"objects\[1\]\.radius: .*greater than 0", msg)
    assert re.search(r"objects\[2\]\.position: expected 3 values \(got 2\)", msg)


def test_error_types() -> None:
    assert issubclass(SceneError, ConfigError) and issubclass(SceneError, HyReachError)
    with pytest.raises(SceneError, match="<inline>"):
        parse_scene({"name": "t"}, source="<inline>")


def test_committed_json_schema_is_current(tmp_path: Path) -> None:
    committed = (REPO / "docs" / "scene.schema.json").read_text(encoding="utf-8")
    assert committed == json_schema_text(), "run: python -m sim_backend.scenes.schema_doc"
    written = write_json_schema(tmp_path / "sub" / "schema.json")
    assert written.read_text(encoding="utf-8") == committed
    schema = json.loads(committed)
    assert {"home", "name"} <= set(schema["required"])
    assert "Box" in schema["$defs"] and "PlantSpec" in schema["$defs"]


def test_documented_example_loads(tmp_path: Path) -> None:
    doc = (REPO / "docs" / "scene_format.md").read_text(encoding="utf-8")
    example = doc.split("## Example", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    scene = load_scene(_write(tmp_path, example))
    assert scene.name == "my_desk" and scene.goals[0].name == "red apple"
