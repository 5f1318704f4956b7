"""`hyreach collect`, `hyreach train-controller`, `hyreach control-eval` end to end (tiny)."""

from __future__ import annotations

import json

from clients.cli.main import main
from workers.control.dataset import save_dataset

from .conftest import toy_dataset


def test_collect_then_merge(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["collect", "--out", str(out), "--samples", "3"]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["n_samples"] == 3 and (out / "dataset.json").exists()
    assert main(["collect", "--out", str(out), "--samples", "3", "--merge-only"]) == 0


def test_train_controller_writes_a_checkpoint(tmp_path, capsys):
    data = save_dataset(toy_dataset(60), tmp_path / "toy.npz")
    ckpt = tmp_path / "c.pt"
    args = ["train-controller", "--dataset", str(data), "--out", str(ckpt), "--epochs", "2"]
    assert main([*args, "--width", "32", "--bottleneck", "16", "--blocks", "2"]) == 0
    out = capsys.readouterr().out
    summary = json.loads(out[out.index("{\n") :])
    assert ckpt.exists() and summary["epochs"] == 2 and summary["bytes"] == ckpt.stat().st_size


def test_control_eval_json(capsys):
    assert main(["control-eval", "--trials", "1", "--open-loop-only", "--json", "--seed", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 1 and out["open_cm"]["median"] >= 0.0
