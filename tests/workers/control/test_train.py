"""Training lowers the loss, is reproducible, and checkpoints round-trip; every ablation
format trains a network of the right input size."""

from __future__ import annotations

import io

import numpy as np
import torch

from workers.control.ablation import ABLATION_FORMATS, train_formats
from workers.control.model import NetConfig, Pose2ActNet
from workers.control.policy import Pose2ActPolicy, save_checkpoint
from workers.control.train import TrainConfig, train

from .conftest import toy_dataset

SMALL = TrainConfig(epochs=12, width=64, bottleneck=32, n_blocks=3, batch_size=256, lr=3e-3)


def test_default_network_is_20_layers_and_small():
    net = Pose2ActNet(NetConfig())
    n_linear = sum(isinstance(m, torch.nn.Linear) for m in net.modules())
    assert n_linear == 20 == NetConfig().n_linear
    assert net.n_params() * 4 < 3e6  # float32 bytes: a few MB at most


def test_short_training_lowers_the_loss_and_is_reproducible():
    ds = toy_dataset(300)
    a = train(ds, SMALL, log=io.StringIO())
    b = train(ds, SMALL, log=io.StringIO())
    losses = [h["train_loss"] for h in a.history]
    assert losses[-1] < 0.5 * losses[0]
    assert a.history[-1]["val_loss"] < a.history[0]["val_loss"]
    assert [h["train_loss"] for h in b.history] == losses  # same seed, same run
    vals = [h["val_loss"] for h in a.history]
    assert a.metrics["best_epoch"] == 1 + int(np.argmin(vals))  # the best-validation weights
    assert a.metrics["val_loss"] == min(vals)
    assert set(a.split) == {"train", "val", "test"}
    assert not set(a.split["test"]) & set(a.split["train"])


def test_checkpoint_round_trip_predicts_the_same(tmp_path):
    ds = toy_dataset(120)
    result = train(ds, SMALL.model_copy(update={"epochs": 2}), log=io.StringIO())
    path = save_checkpoint(result, tmp_path / "p.pt", ds.meta)
    policy = Pose2ActPolicy.load(path)
    live = Pose2ActPolicy.from_result(result)
    T = ds.T_sensed
    np.testing.assert_allclose(
        policy.predict_batch(T[:5], T[5:10]), live.predict_batch(T[:5], T[5:10]), rtol=1e-6
    )
    assert policy.predict(T[0], T[1]).shape == (9,)
    lo, _hi = policy.output_range
    np.testing.assert_allclose(lo, ds.meta["actuation_lower"])
    np.testing.assert_array_equal(policy.info["split"]["test"].numpy(), result.split["test"])


def test_ablation_formats_build_the_right_input_sizes(tmp_path):
    ds = toy_dataset(80)
    cfg = SMALL.model_copy(update={"epochs": 1})
    paths = train_formats(ds, cfg, tmp_path, log=io.StringIO())
    assert set(paths) == set(ABLATION_FORMATS)
    for fmt, path in paths.items():
        policy = Pose2ActPolicy.load(path)
        assert policy.input_format is fmt
        assert policy.net.config.in_dim == fmt.dim
        assert policy.predict(ds.T_sensed[0], ds.T_sensed[1]).shape == (9,)
