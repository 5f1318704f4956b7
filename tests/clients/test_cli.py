"""The `hyreach` command line, called as a user would."""

import json
import shutil
import subprocess
import sys

import cv2

from clients.cli.main import main


def test_scenes_lists_the_four_paper_environments(capsys):
    assert main(["scenes", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} >= {"open", "obstacle", "clutter", "holes"}
    assert all(r["goals"] for r in rows)


def _scenes_dir(tmp_path):
    """A scenes directory: a copy of `open` as my_scene.yaml, an `obstacle.yaml` that is `open`
    (a file wins over the built-in of its name), and a README that is no scene."""
    from sim_backend.scenes import builtin_scene_path

    d = tmp_path / "scenes"
    d.mkdir()
    for stem in ("my_scene", "obstacle"):
        shutil.copyfile(builtin_scene_path("open"), d / f"{stem}.yaml")
    (d / "README.md").write_text("not a scene\n")
    return d


def test_scenes_lists_the_files_of_a_scenes_dir_by_stem(tmp_path, capsys):
    d = _scenes_dir(tmp_path)
    assert main(["scenes", "--json", "--scenes-dir", str(d)]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows) == {"open", "obstacle", "clutter", "holes", "my_scene"}
    assert rows["my_scene"]["source"] == str(d.resolve() / "my_scene.yaml")
    assert rows["my_scene"]["goals"] == rows["open"]["goals"]
    assert rows["obstacle"]["source"] == str(d.resolve() / "obstacle.yaml")
    assert rows["obstacle"]["description"] == rows["open"]["description"]  # the file's
    assert rows["clutter"]["source"] == "built-in"
    assert main(["scenes", "--scenes-dir", str(d)]) == 0  # the text listing too
    text = capsys.readouterr().out
    assert f"file: {d.resolve() / 'my_scene.yaml'}" in text and "README" not in text


def test_scenes_honours_hyreach_scenes_dir_and_flags_a_bad_file(tmp_path, capsys, monkeypatch):
    d = _scenes_dir(tmp_path)
    (d / "broken.yaml").write_text("name: broken\nhome: [0, 0, 0]\n")
    monkeypatch.setenv("HYREACH_SCENES_DIR", str(d))
    assert main(["scenes", "--json"]) == 1  # a file there does not load
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert "my_scene" in rows and "goals" in rows["my_scene"]
    assert "broken.yaml" in rows["broken"]["error"] and "home" in rows["broken"]["error"]
    other = tmp_path / "other"
    other.mkdir()
    assert main(["scenes", "--json", "--scenes-dir", str(other)]) == 0  # the flag wins
    assert {r["name"] for r in json.loads(capsys.readouterr().out)} == {
        "open",
        "obstacle",
        "clutter",
        "holes",
    }
    assert main(["scenes", "--scenes-dir", str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_snapshot_writes_both_pictures_and_prints_the_pose(tmp_path, capsys):
    assert main(["sim", "snapshot", "--scene", "holes", "--seed", "2", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    tip = cv2.imread(out["files"]["tip_camera"])
    world = cv2.imread(out["files"]["third_person"])
    assert tip is not None and world is not None
    assert tip.shape == (240, 320, 3) and world.shape == (480, 640, 3)
    assert len(out["tip_pose_sensed"]["position_m"]) == 3
    assert len(out["tip_pose_sensed"]["quaternion_xyzw"]) == 4
    assert out["scene"] == "holes" and out["seed"] == 2


def test_a_bad_scene_file_is_one_clear_message(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nhome: [0, 0, 0]\n")
    assert main(["sim", "snapshot", "--scene", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "home" in err
    assert not list(tmp_path.glob("*.png"))


def test_urdf_goes_to_stdout(capsys):
    assert main(["sim", "urdf"]) == 0
    assert capsys.readouterr().out.startswith("<?xml")


def test_console_script_is_installed():
    exe = sys.prefix + "/bin/hyreach"
    result = subprocess.run([exe, "sim", "--help"], capture_output=True, text=True, check=False)
    assert result.returncode == 0 and "snapshot" in result.stdout


def test_plan_writes_json_and_a_picture(tmp_path, capsys):
    rc = main(["plan", "--scene", "open", "--goal-object", "blue mug", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["ok"]
    img = cv2.imread(out["picture"])
    assert img is not None and img.shape == (480, 640, 3)
    saved = json.loads(next(tmp_path.glob("*.json")).read_text())
    assert len(saved["waypoints"][0]) == 9 and max(saved["rigid_hits"]) == 0


def test_plan_names_an_unknown_goal(tmp_path, capsys):
    assert (
        main(["plan", "--scene", "open", "--goal-object", "unicorn", "--out", str(tmp_path)]) == 2
    )
    assert "unicorn" in capsys.readouterr().err


def test_perceive_writes_cloud_grid_images_and_json(tmp_path, capsys):
    from hyreach.occupancy import OccupancyGrid

    args = ["perceive", "--scene", "open", "--goal", "the blue mug", "--rounds", "0"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["found"] and out["reconstructor"] == "stereo"
    assert out["truth_error_m"]["blue mug"] < 0.03
    assert len(out["candidates"]) >= 1 and len(out["touch_candidates"]) >= 1
    assert (tmp_path / "cloud.ply").read_bytes().startswith(b"ply\nformat binary_little_endian")
    grid = OccupancyGrid.load(tmp_path / "grid.npz")
    assert grid.counts()["occupied"] > 0
    view = cv2.imread(str(tmp_path / "view_00.png"))
    assert view is not None and view.shape == (240, 320, 3)
    saved = json.loads((tmp_path / "perception.json").read_text())
    assert saved["target"]["label"] == "blue mug"


def test_perceive_refuses_a_malformed_goal(tmp_path, capsys):
    assert main(["perceive", "--scene", "open", "--goal", "  ", "--out", str(tmp_path)]) == 2
    assert "empty" in capsys.readouterr().err
