"""The `hyreach` command line, called as a user would."""

import json
import subprocess
import sys

import cv2

from clients.cli.main import main


def test_scenes_lists_the_four_paper_environments(capsys):
    assert main(["scenes", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} >= {"open", "obstacle", "clutter", "holes"}
    assert all(r["goals"] for r in rows)


def test_snapshot_writes_both_pictures_and_prints_the_pose(tmp_path, capsys):
    assert main(["sim", "snapshot", "--scene", "holes", "--seed", "2", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    tip = cv2.imread(out["files"]["tip_camera"])
    world = cv2.imread(out["files"]["third_person"])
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
    assert img.shape == (480, 640, 3)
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
    assert cv2.imread(str(tmp_path / "view_00.png")).shape == (240, 320, 3)
    saved = json.loads((tmp_path / "perception.json").read_text())
    assert saved["target"]["label"] == "blue mug"


def test_perceive_refuses_a_malformed_goal(tmp_path, capsys):
    assert main(["perceive", "--scene", "open", "--goal", "  ", "--out", str(tmp_path)]) == 2
    assert "empty" in capsys.readouterr().err
