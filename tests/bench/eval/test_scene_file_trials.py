"""`hyreach eval --scenes FILE,...`: a scene file's trials are keyed by its stem, draw their goal
objects and phrases from the file, and the embedded stack's arms get the staged copy; a bad
file is one line naming it and the field; an external gateway's arms cannot get a file."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from bench.eval.run import eval_scenes, run_eval
from bench.eval.service import embedded_spec
from bench.eval.trials import trial_plan
from hyreach.errors import HyReachError, SceneError
from server.stack import Stack
from sim_backend.scenes import SCENES_DIR_ENV, builtin_scene_path


def _scene(path: Path, radius: float = 0.035) -> Path:
    """The built-in `open` scene with only its red apple (of `radius`), named "the plum"."""
    data = yaml.safe_load(builtin_scene_path("open").read_text())
    data["goals"] = [g for g in data["goals"] if g["name"] == "red apple"]
    data["goals"][0]["phrases"] = ["the plum"]
    data["goals"][0]["shape"]["radius"] = radius
    data["randomization"]["jitter"] = data["randomization"]["jitter"][:1]  # the apple's
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_files_trials_use_its_goals_and_phrases(tmp_path: Path) -> None:
    mine = _scene(tmp_path / "in" / "my_scene.yaml")
    out = tmp_path / "run"
    names, catalog = eval_scenes(["open", str(mine)], None, out)
    assert names == ["open", "my_scene"]
    assert (out / "scenes" / "my_scene.yaml").read_bytes() == mine.read_bytes()
    plan = trial_plan(names, ["ours"], 6, 0, scenes_from=catalog)
    own = [s for s in plan if s.scene == "my_scene"]
    assert len(own) == 6 and own[0].key == "my_scene/ours/tau6/0"
    assert {s.goal_object for s in own} == {"red apple"}
    assert {s.goal_phrase for s in own} <= {"the red apple", "red apple", "the plum"}
    arm = Stack(embedded_spec(out, 1, False, catalog.dirs)).worker_args("arm", "arm0")
    assert arm[arm.index("--scenes-dir") + 1] == str((out / "scenes").resolve())


def test_a_name_in_the_scenes_dir_of_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _scene(tmp_path / "mine" / "desk.yaml")
    monkeypatch.setenv(SCENES_DIR_ENV, str(tmp_path / "mine"))
    names, catalog = eval_scenes(["desk"], "http://127.0.0.1:1", tmp_path / "run")
    assert names == ["desk"] and catalog.load("desk").goals[0].phrases == ("the plum",)


def test_bad_files_and_files_for_another_gateway_are_refused(tmp_path: Path) -> None:
    bad = _scene(tmp_path / "bad.yaml", radius=-0.01)
    with pytest.raises(SceneError) as info:
        eval_scenes([str(bad)], None, tmp_path / "run")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(f"{bad}: invalid scene (1 problem): goals[0].shape.radius")
    good = _scene(tmp_path / "good.yaml")
    with pytest.raises(HyReachError, match="behind --url resolve scene names only"):
        eval_scenes([str(good)], "http://127.0.0.1:1", tmp_path / "run")


def test_run_eval_records_a_files_trials_by_its_stem(tmp_path: Path) -> None:
    mine = _scene(tmp_path / "my_scene.yaml")
    args = argparse.Namespace(
        scenes=f"{mine}", methods="img2act", trials=2, seed=0, out=str(tmp_path / "run"),
        workers=1, taus="", option=None, url=None, api_key=None, ready_timeout=5.0,
        img2act_models=str(tmp_path / "no_such_model_{scene}.pt"), retry_not_run=False,
    )  # fmt: skip
    records = run_eval(args)  # img2act without a model: recorded "not run", no stack started
    assert [r.key for r in records] == ["my_scene/img2act/tau6/0", "my_scene/img2act/tau6/1"]
    assert all("no Img2Act model for scene my_scene" in r.note for r in records)
