"""Scene names from scenes directories and the built-ins; staging scene files for the service."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hyreach.errors import SceneError
from sim_backend.scenes import (
    SCENES_DIR_ENV,
    SceneCatalog,
    builtin_scene_path,
    scenes_dirs_from_env,
    service_scenes,
    stage_scene_files,
)
from sim_backend.scenes.catalog import one_line


def _scene_file(path: Path, **changes: object) -> Path:
    """The built-in `open` scene with `changes` to its top-level fields, written to `path`."""
    data = yaml.safe_load(builtin_scene_path("open").read_text())
    data.update(changes)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_directory_scene_is_named_by_its_stem(tmp_path: Path) -> None:
    mine = _scene_file(tmp_path / "my_scene.yaml", name="desk")
    (tmp_path / "notes.txt").write_text("not a scene")
    (tmp_path / "has space.yaml").write_text("not nameable")
    cat = SceneCatalog((tmp_path,))
    assert cat.path("my_scene") == mine
    assert cat.load("my_scene").name == "desk"
    assert cat.names() == ["clutter", "holes", "my_scene", "obstacle", "open"]
    assert cat.path("open") == builtin_scene_path("open")
    assert cat.resolve(str(mine)) == mine  # a path stays a path


def test_first_directory_wins_and_shadows_builtins(tmp_path: Path) -> None:
    a = _scene_file(tmp_path / "a" / "open.yaml", description="mine")
    _scene_file(tmp_path / "b" / "open.yaml")
    assert SceneCatalog((tmp_path / "a", tmp_path / "b")).path("open") == a


def test_unknown_and_bad_names_list_what_is_there(tmp_path: Path) -> None:
    _scene_file(tmp_path / "my_scene.yaml")
    with pytest.raises(SceneError) as info:
        SceneCatalog((tmp_path,)).path("nope")
    msg = str(info.value)
    assert "'nope'" in msg and "clutter, holes, obstacle, open" in msg
    assert f"{tmp_path}: my_scene" in msg
    with pytest.raises(SceneError, match="no scenes directory is set"):
        SceneCatalog().path("nope")
    with pytest.raises(SceneError, match="not a scene name"):
        SceneCatalog().path("a b")


def test_ambiguous_name_and_missing_directory(tmp_path: Path) -> None:
    _scene_file(tmp_path / "x.yaml")
    _scene_file(tmp_path / "x.json")
    with pytest.raises(SceneError, match=r"'x' is ambiguous .*x\.json, x\.yaml"):
        SceneCatalog((tmp_path,)).path("x")
    with pytest.raises(SceneError, match="not a directory"):
        SceneCatalog((tmp_path / "gone",))


def test_dirs_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(SCENES_DIR_ENV, f"{tmp_path / 'a'}:{tmp_path / 'b'}")
    assert scenes_dirs_from_env() == (tmp_path / "a", tmp_path / "b")
    monkeypatch.delenv(SCENES_DIR_ENV)
    assert scenes_dirs_from_env() == ()


def test_staged_names_never_shadow_a_builtin(tmp_path: Path) -> None:
    files = [
        _scene_file(tmp_path / "in" / "open.yaml"),
        _scene_file(tmp_path / "in" / "my desk.yml"),
        _scene_file(tmp_path / "other" / "open.yaml"),
    ]
    dest = tmp_path / "staged"
    dest.mkdir()
    (dest / "stale.yaml").write_text("left from an earlier run")
    names = stage_scene_files([*files, files[0]], dest)
    assert list(names.values()) == ["open-2", "my_desk", "open-3"]
    assert sorted(p.name for p in dest.iterdir()) == ["my_desk.yml", "open-2.yaml", "open-3.yaml"]
    assert (dest / "open-2.yaml").read_bytes() == files[0].read_bytes()


def test_a_bad_file_is_one_line_naming_file_and_field(tmp_path: Path) -> None:
    good = _scene_file(tmp_path / "good.yaml")
    objects = yaml.safe_load(good.read_text())["objects"]
    objects[0]["size"] = [1.5, 1.2]  # the table: two values of three
    bad = _scene_file(tmp_path / "bad.yaml", objects=objects)
    with pytest.raises(SceneError) as info:
        stage_scene_files([good, bad], tmp_path / "staged")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{bad}: invalid scene (1 problem): objects[0].size: expected 3")
    assert not (tmp_path / "staged").exists()  # nothing copied


def test_service_scenes_mixes_names_and_files(tmp_path: Path) -> None:
    mine = _scene_file(tmp_path / "mine.yaml")
    names, cat = service_scenes(["open", str(mine)], (), tmp_path / "staged")
    assert names == ["open", "mine"]
    assert cat.dirs == ((tmp_path / "staged").resolve(),)
    assert cat.load("mine") == cat.load("open")
    names, cat = service_scenes(["open"], (), tmp_path / "unused")
    assert names == ["open"] and cat.dirs == () and not (tmp_path / "unused").exists()
    with pytest.raises(SceneError, match="unknown scene 'nope'"):
        service_scenes(["nope"], (), tmp_path / "unused")


def test_one_line() -> None:
    text = "f.yaml: invalid scene (2 problems):\n  a: x\n  b: y"
    assert one_line(text) == "f.yaml: invalid scene (2 problems): a: x; b: y"
