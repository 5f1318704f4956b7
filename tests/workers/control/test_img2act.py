"""Img2Act: the image dataset round-trips and resumes, a short training lowers the loss, the
committed per-scene checkpoints load and give actuations the safety filter passes, and the
image closed loop runs through the filter (NaN outputs are rejected)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from hyreach.errors import ConfigError
from workers.control.img2act.data import (
    ImageDataset,
    background_share,
    collect_images,
    concat_images,
    load_images,
)
from workers.control.img2act.model import NetConfig
from workers.control.img2act.policy import CHECKPOINT_DIR, Img2ActPolicy
from workers.control.img2act.run import evaluate_img2act, reach_with_img2act
from workers.control.img2act.train import TrainConfig, train_img2act
from workers.control.safety import SafetyFilter
from workers.control.sweep import SweepSpec

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
LO, HI = SweepSpec().bounds()
SMALL = NetConfig(hw=(24, 32), channels=(8, 8, 16, 16), reduce=8, feat=16, hidden=32)


def synthetic(n: int, seed: int = 0) -> ImageDataset:
    """n rows whose 24x32 image is a function of the actuation (a bright square whose place
    and colour follow u): no simulator, only to exercise training."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(LO, HI, (n, 9))
    z = (u - LO) / (HI - LO)
    rgb = np.full((n, 24, 32, 3), 60, np.uint8)
    for i in range(n):
        r, c = int(z[i, 1] * 16), int(z[i, 2] * 24)
        rgb[i, r : r + 8, c : c + 8] = (255 * z[i, 6:9]).astype(np.uint8)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = z[:, :3]
    ones, zeros = np.ones(n, bool), np.zeros(n, bool)
    return ImageDataset(np.arange(n), u, rgb, T, ones, zeros)


def test_collect_round_trip_and_resume(tmp_path, arm):
    spec = SweepSpec(n_samples=6, seed=2)
    path = collect_images(spec, tmp_path, "open", chunk=3, log=io.StringIO(), backend=arm)
    ds = load_images(tmp_path)
    assert len(ds) == 6 and ds.rgb.shape[1:] == (120, 160, 3) and ds.rgb.dtype == np.uint8
    assert ds.rgb.std() > 5  # real frames, not blank ones
    meta = json.loads((tmp_path / "images.json").read_text())
    assert meta["scene"] == "open" and meta["n_samples"] == 6 and meta["sweep"]["seed"] == 2
    stamp = path.stat().st_mtime_ns
    (tmp_path / "chunks" / "chunk_00003.npz").unlink()  # interrupted: one chunk missing
    collect_images(spec, tmp_path, "open", chunk=3, log=io.StringIO(), backend=arm)
    again = load_images(path)
    np.testing.assert_array_equal(again.index, ds.index)
    assert path.stat().st_mtime_ns != stamp
    with pytest.raises(ConfigError, match="different sweep"):
        collect_images(SweepSpec(n_samples=7), tmp_path, "open", chunk=3, backend=arm)
    with pytest.raises(ConfigError, match="not found"):
        load_images(tmp_path / "nowhere")


def test_background_share_and_concat():
    a, b = synthetic(4), synthetic(3, seed=1)
    white = np.full((1, 8, 8, 3), 250, np.uint8)
    assert background_share(white)[0] == 1.0 and background_share(a.rgb).max() < 0.5
    both = concat_images([a, b])
    assert len(both) == 7 and len(set(both.index.tolist())) == 7


def test_short_training_lowers_the_loss_and_round_trips(tmp_path):
    ds = synthetic(60)
    cfg = TrainConfig(epochs=4, batch_goals=16, lr=3e-3, net=SMALL)
    policy = train_img2act(ds, LO, HI, cfg, log=io.StringIO(), meta={"scene": "toy"})
    h = policy.info["history"]
    assert h[-1]["train_loss"] < h[0]["train_loss"]
    assert len(policy.info["test_actuations"]) == policy.info["n_test"] == 6
    back = Img2ActPolicy.load(policy.save(tmp_path / "i2a.pt"))
    u0 = policy.predict(ds.rgb[0], ds.rgb[1])
    assert np.all(np.abs(back.predict(ds.rgb[0], ds.rgb[1]) - u0) <= 0.01 * (HI - LO))  # fp16
    # fine-tuning starts from the given weights and keeps their image standardisation
    tuned = train_img2act(ds, LO, HI, cfg.model_copy(update={"epochs": 1}), init=back,
                          log=io.StringIO())  # fmt: skip
    np.testing.assert_array_equal(tuned.img_mean, back.img_mean)


def test_bad_checkpoints_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        Img2ActPolicy.load(tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="unreadable"):
        Img2ActPolicy.load(tmp_path / "junk.pt")


@pytest.mark.parametrize("scene", ["open", "obstacle", "holes", "clutter"])
def test_committed_checkpoints_load_and_pass_the_filter(scene):
    path = CHECKPOINT_DIR / f"{scene}.pt"
    assert path.exists() and path.stat().st_size <= 1.5e6
    policy = Img2ActPolicy.load(path)
    info = policy.info
    for key in ("n_samples", "n_usable", "best_epoch", "val_loss", "date", "history"):
        assert key in info
    assert "seed" in info["train_config"] and "epochs" in info["train_config"]
    assert info["scene"] == scene and info["val_loss"] < info["mean_predictor_val_loss"]
    rng = np.random.default_rng(0)
    imgs = rng.integers(0, 255, (2, 60, 80, 3), dtype=np.uint8)
    u = policy.predict(imgs[0], imgs[1])
    assert u.shape == (9,) and np.all(np.isfinite(u))
    f = SafetyFilter(LO - 1, HI + 1, box_lower=policy.u_lo, box_upper=policy.u_hi)
    cmd = f(u, HOME)
    assert not cmd.rejected and np.all(cmd.applied >= LO - 1e-9) and np.all(cmd.applied <= HI)


def test_reach_runs_through_the_filter_and_rejects_nan(arm, tmp_path):
    policy = train_img2act(synthetic(30), LO, HI, TrainConfig(epochs=1, net=SMALL),
                           log=io.StringIO())  # fmt: skip
    goal = SweepSpec(n_samples=8, seed=3).actuations[5]
    r = reach_with_img2act(arm, policy, goal_actuation=goal, home=HOME, max_steps=2)
    assert 1 <= r.steps <= 2 and r.trace.shape == (r.steps, 9) and np.all(np.isfinite(r.trace))
    step = np.abs(r.trace[0] - HOME)
    assert step[:6].max() <= 0.3 + 1e-9 and step[6:].max() <= 40 + 1e-9  # rate limits hold
    policy.predict = lambda cur, goal: np.full(9, np.nan)  # adversarial network output
    blank = np.zeros((60, 80, 3), np.uint8)
    bad = reach_with_img2act(arm, policy, goal_image=blank, home=HOME, max_steps=2, mode="direct")
    assert bad.rejected == bad.steps and np.allclose(bad.applied, arm.actuate(HOME).applied)
    with pytest.raises(ConfigError, match="exactly one"):
        reach_with_img2act(arm, policy, home=HOME)
    trials = evaluate_img2act(arm, Img2ActPolicy.load(CHECKPOINT_DIR / "open.pt"),
                              np.array([goal]), HOME, max_steps=1, limit=1)  # fmt: skip
    assert len(trials) <= 1 and all(np.isfinite(t.closed_cm) for t in trials)
