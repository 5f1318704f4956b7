"""Img2Act: images are collected by the sweep, the CNN trains and predicts nine actuations,
and its closed loop runs through the safety filter."""

from __future__ import annotations

import io

import numpy as np

from workers.control.img2act.data import IMAGE_HW, collect_images, load_images
from workers.control.img2act.run import evaluate_img2act
from workers.control.img2act.train import Img2ActPolicy, train_img2act
from workers.control.sweep import SweepSpec

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


def test_collect_train_and_run(tmp_path, arm):
    spec = SweepSpec(n_samples=24, seed=2)
    path = collect_images(spec, tmp_path, "open", chunk=12, log=io.StringIO(), backend=arm)
    ds = load_images(path)
    assert ds.rgb.shape == (24, *IMAGE_HW, 3) and ds.rgb.dtype == np.uint8
    assert ds.rgb.std() > 5  # real images, not blank frames
    lo, hi = spec.bounds()
    policy = train_img2act(ds, lo, hi, epochs=3, batch_size=32, log=io.StringIO())
    h = policy.info["history"]
    assert h[-1]["train_loss"] < h[0]["train_loss"]
    back = Img2ActPolicy.load(policy.save(tmp_path / "i2a.pt"))
    u = back.predict(ds.rgb[0], ds.rgb[1])
    np.testing.assert_allclose(u, policy.predict(ds.rgb[0], ds.rgb[1]), rtol=1e-5)
    trials = evaluate_img2act(arm, back, spec.actuations[:3], HOME, max_steps=2, limit=1)
    assert len(trials) == 1 and np.isfinite(trials[0].closed_cm)
