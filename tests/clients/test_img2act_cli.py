"""`hyreach img2act collect | train | eval`: bad input gives a one-line error and exit code 2
(argparse: 2 with usage), never a traceback."""

from __future__ import annotations

import pytest

from clients.cli.main import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["img2act", "collect", "--scene", "open", "--count", "0", "--out", "x"], "--count"),
        (["img2act", "train", "--scene", "open", "--data", "no/such/dir"], "not found"),
        (["img2act", "train", "--scene", "open", "--data", "d", "--epochs", "0"], "--epochs"),
        (["img2act", "eval", "--scene", "open", "--trials", "0"], "--trials"),
        (
            ["img2act", "train", "--scene", "open", "--data", "d", "--max-background", "0"],
            "max_background",
        ),
        (["img2act", "eval", "--scene", "open", "--checkpoint", "no.pt"], "not found"),
    ],
)
def test_bad_arguments_are_clear_errors(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hyreach: error:") and message in err


@pytest.mark.parametrize(
    "argv",
    [
        ["img2act", "collect", "--scene", "moon", "--count", "3", "--out", "x"],
        ["img2act", "collect", "--scene", "open", "--count", "three", "--out", "x"],
        ["img2act", "train", "--scene", "open"],
        ["img2act"],
    ],
)
def test_malformed_command_lines_exit_with_usage(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and "usage:" in capsys.readouterr().err


def test_eval_refuses_another_scenes_checkpoint(capsys):
    argv = ["img2act", "eval", "--scene", "holes", "--checkpoint",
            "workers/control/img2act/checkpoints/open.pt"]  # fmt: skip
    assert main(argv) == 2
    assert "trained for scene 'open'" in capsys.readouterr().err


def test_train_refuses_another_scenes_data(tmp_path, capsys):
    import json

    import numpy as np

    from workers.control.img2act.data import FIELDS

    n = 12
    arrays = dict.fromkeys(FIELDS)
    arrays |= {"index": np.arange(n), "applied": np.zeros((n, 9)), "rgb": np.zeros((n, 6, 8, 3),
               np.uint8), "T_sensed": np.tile(np.eye(4), (n, 1, 1)), "settled": np.ones(n, bool),
               "contact": np.zeros(n, bool)}  # fmt: skip
    np.savez(tmp_path / "images.npz", **arrays)
    (tmp_path / "images.json").write_text(json.dumps({"scene": "clutter"}))
    assert main(["img2act", "train", "--scene", "open", "--data", str(tmp_path)]) == 2
    assert "not 'open'" in capsys.readouterr().err
