"""Training Img2Act per scene: (current image, goal image) -> the goal's actuation, MSE (sum over
the nine normalised actuations, the paper's Eq. 3), seeded and deterministic.

Pairs as the pose controller's (`workers.control.pairs`): every training row is a goal whose
label is its applied actuation; its currents are a near row (among its `k_near` nearest in
normalised actuation space), far rows, and itself. To spend the encoder (the costly part) well,
a step takes `batch_goals` goals and one near partner each, encodes those 2B images once, and
forms from the features: near pairs both ways (partner -> goal, goal -> partner), `n_far` far
pairs per goal (another goal of the batch as the current) and the self pair. Loss weights
near : far : self = 4 : 3 : 1, as the pose controller's pair counts.

Augmentation (training only, per image): brightness x U(0.8, 1.2), per-channel gain
x U(0.92, 1.08), Gaussian pixel noise (sd 0.02). No geometric augmentation: a shifted view
is another tip pose, i.e. a wrong label.

Rows whose image is more than `max_background` empty background (an image-only measure) are
left out: a view of nothing says nothing about the pose. A training-only auxiliary loss
(`aux_pose_weight`) asks the encoder for each image's sensed tip pose (standardised position
and 6-D rotation; the pose sensor's reading at collection, a label like the actuation), which
the network never gets at inference.

Split 80/10/10 by row (seeded); validation is on fixed pairs (goals from the validation rows,
currents from the training rows: 3 near of 16, 2 far, self), the weights of the best
validation epoch are kept. Fine-tuning (`init`) starts from another scene's weights and keeps
its image standardisation.
"""

from __future__ import annotations

import math
import sys
import time
from datetime import UTC, datetime
from typing import Any, TextIO

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from hyreach.errors import ConfigError
from hyreach.se3 import Array
from workers.control.img2act.data import ImageDataset, background_share, downsample_batch
from workers.control.img2act.model import Img2ActNet, NetConfig, n_params, to_tensor
from workers.control.img2act.policy import Img2ActPolicy
from workers.control.pairs import PairSampler, split_rows

W_NEAR, W_FAR, W_SELF = 4.0, 3.0, 1.0


class TrainConfig(BaseModel):
    """Img2Act training settings (stored in the checkpoint)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    epochs: int = Field(40, gt=0)
    batch_goals: int = Field(64, gt=1, description="goals per step; 2x images encoded")
    n_far: int = Field(4, ge=0)
    k_near: int = Field(16, gt=0)
    lr: float = Field(2e-3, gt=0)
    lr_min: float = Field(2e-5, gt=0)
    weight_decay: float = Field(1e-4, ge=0)
    augment: bool = True
    max_background: float = Field(
        0.9, gt=0, le=1, description="drop rows whose image is more empty background than this"
    )
    aux_pose_weight: float = Field(
        1.0, ge=0, description="weight of the auxiliary loss on each image's sensed tip pose"
    )
    seed: int = 0
    threads: int = Field(1, gt=0)
    net: NetConfig = NetConfig()


def _augment(x: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    """(B, 3, h, w) in [0, 1] -> photometrically jittered, clamped to [0, 1]."""
    b = x.shape[0]
    bright = 0.8 + 0.4 * torch.rand(b, 1, 1, 1, generator=g)
    gain = 0.92 + 0.16 * torch.rand(b, 3, 1, 1, generator=g)
    noise = 0.02 * torch.randn(x.shape, generator=g)
    return (x * bright * gain + noise).clamp(0.0, 1.0)


def _sq(pred: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
    return torch.sum((pred - label) ** 2, dim=1)


def pair_loss(policy: Img2ActPolicy, x: torch.Tensor, labels: torch.Tensor,
              cur: np.ndarray, goal: np.ndarray) -> float:  # fmt: skip
    """Mean Eq. 3 loss over index pairs into standardised images `x` (N, 3, h, w), no grad."""
    net = policy.net
    net.eval()
    total = 0.0
    with torch.no_grad():
        for b in range(0, len(cur), 512):
            c, gl = cur[b : b + 512], goal[b : b + 512]
            total += float(_sq(net(x[c], x[gl]), labels[gl]).sum())
    return total / max(len(cur), 1)


def pose_targets(T: np.ndarray) -> np.ndarray:
    """(N, 4, 4) sensed tip poses -> (N, 9): position (m) and the rotation's first two columns."""
    return np.concatenate([T[:, :3, 3], T[:, :3, 0], T[:, :3, 1]], axis=1)


def _step_loss(net: Img2ActNet, xg: torch.Tensor, xn: torch.Tensor, yg: torch.Tensor,
               yn: torch.Tensor, n_far: int, g: torch.Generator,
               pose: torch.Tensor, w_pose: float) -> torch.Tensor:  # fmt: skip
    b = len(xg)
    f = net.encode(torch.cat([xg, xn]))
    fg, fn = f[:b], f[b:]
    near = torch.cat([_sq(net.fuse(fn, fg), yg), _sq(net.fuse(fg, fn), yn)]).mean()
    self_ = _sq(net.fuse(fg, fg), yg).mean()
    loss = W_NEAR * near + W_SELF * self_
    if n_far:
        shift = torch.randint(1, b, (n_far,), generator=g)
        far = torch.cat([_sq(net.fuse(fg.roll(int(s), 0), fg), yg) for s in shift]).mean()
        loss = loss + W_FAR * far
    loss = loss / (W_NEAR + W_SELF + (W_FAR if n_far else 0.0))
    if w_pose > 0:
        loss = loss + w_pose * _sq(net.pose_head(f), pose).mean()
    return loss


def _pose_error_cm(net: Img2ActNet, x: torch.Tensor, target: np.ndarray, mean: np.ndarray,
                   std: np.ndarray) -> dict[str, float]:  # fmt: skip
    """Diagnostic: how well the auxiliary head reads the tip position (cm) from held-out
    images (median, mean), and the median error of always guessing the training mean."""
    net.eval()
    with torch.no_grad():
        p = net.pose_head(net.encode(x)).numpy() * std + mean
    err = 100 * np.linalg.norm(p[:, :3] - target[:, :3], axis=1)
    guess = 100 * np.linalg.norm(mean[:3] - target[:, :3], axis=1)
    return {"median": float(np.median(err)), "mean": float(err.mean()),
            "mean_guess_median": float(np.median(guess))}  # fmt: skip


def train_img2act(
    ds: ImageDataset,
    u_lo: Array,
    u_hi: Array,
    config: TrainConfig | None = None,
    init: Img2ActPolicy | None = None,
    log: TextIO = sys.stdout,
    meta: dict[str, Any] | None = None,
) -> Img2ActPolicy:
    """Train (or fine-tune `init`) on the usable rows of `ds`; `u_lo`/`u_hi` (9,) the output
    range (the sweep's bounds). Returns the policy with the best validation weights and its
    training record in `info`."""
    cfg = config or TrainConfig()
    if init is not None:
        cfg = cfg.model_copy(update={"net": init.net.config})
    torch.manual_seed(cfg.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    n_all = len(ds)
    ds = ds.subset(ds.usable())
    n_usable = len(ds)
    ds = ds.subset(background_share(ds.rgb) <= cfg.max_background)
    if len(ds) < 10:
        raise ConfigError(
            f"only {len(ds)} usable images (settled, contact-free, a view of the scene); need >= 10"
        )
    u_lo, u_hi = np.asarray(u_lo, float), np.asarray(u_hi, float)
    u_norm = 2.0 * (ds.applied - u_lo) / (u_hi - u_lo) - 1.0
    split = split_rows(len(ds), cfg.seed, val=0.1, test=0.1)
    tr = split["train"]
    raw = to_tensor(downsample_batch(ds.rgb, cfg.net.hw))
    if init is not None:
        mean, std = init.img_mean, init.img_std
    else:
        mean = raw[tr].mean(dim=(0, 2, 3)).numpy().astype(float)
        std = raw[tr].std(dim=(0, 2, 3)).clamp_min(1e-3).numpy().astype(float)
    net = init.net if init is not None else Img2ActNet(cfg.net)
    policy = Img2ActPolicy(net, u_lo, u_hi, mean, std)
    m = torch.as_tensor(mean, dtype=torch.float32).view(1, 3, 1, 1)
    s = torch.as_tensor(std, dtype=torch.float32).view(1, 3, 1, 1)
    x_std = (raw - m) / s
    labels = torch.as_tensor(u_norm, dtype=torch.float32)
    p_raw = pose_targets(ds.T_sensed)
    p_mean, p_std = p_raw[tr].mean(0), p_raw[tr].std(0).clip(1e-3)
    pz = (p_raw - p_mean) / p_std
    poses = torch.as_tensor(pz, dtype=torch.float32)
    nb = PairSampler.build(u_norm, tr, tr, cfg.k_near).neighbours
    vc, vg = PairSampler.build(u_norm, split["val"], tr, 16, 3, 2).draw(
        np.random.default_rng(cfg.seed + 2)
    )
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(tr) / cfg.batch_goals)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(
        opt, T_max=cfg.epochs * steps_per_epoch, eta_min=cfg.lr_min
    )
    history: list[dict[str, float]] = []
    best: tuple[float, int, dict[str, torch.Tensor]] = (float("inf"), 0, {})
    t0 = time.perf_counter()
    for epoch in range(1, cfg.epochs + 1):
        net.train()
        order = rng.permutation(len(tr))
        total = 0.0
        for b in range(0, len(order), cfg.batch_goals):
            k = order[b : b + cfg.batch_goals]
            if len(k) < 2:
                continue
            gi = tr[k]
            ni = tr[nb[k, rng.integers(0, nb.shape[1], len(k))]]
            xg, xn = raw[gi], raw[ni]
            if cfg.augment:
                xg, xn = _augment(xg, gen), _augment(xn, gen)
            loss = _step_loss(net, (xg - m) / s, (xn - m) / s, labels[gi], labels[ni],
                              cfg.n_far, gen, poses[np.r_[gi, ni]],
                              cfg.aux_pose_weight)  # fmt: skip
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(k)
        v = pair_loss(policy, x_std, labels, vc, vg)
        history.append({"epoch": epoch, "train_loss": total / len(order), "val_loss": v})
        if v < best[0]:
            best = (v, epoch, {k: x.detach().clone() for k, x in net.state_dict().items()})
        print(
            f"[img2act train] epoch {epoch}/{cfg.epochs} train {total / len(order):.4f} "
            f"val {v:.4f} {time.perf_counter() - t0:.0f} s",
            file=log,
            flush=True,
        )
    net.load_state_dict(best[2])
    tc, tg = PairSampler.build(u_norm, split["test"], tr, 16, 3, 2).draw(
        np.random.default_rng(cfg.seed + 3)
    )
    mean_u = labels[tr].mean(0)
    mean_loss = float(torch.mean(torch.sum((labels[vg] - mean_u) ** 2, 1)))
    policy.info = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "train_config": cfg.model_dump(mode="json"),
        "n_samples": n_all,
        "n_usable": n_usable,
        "n_trained_on": len(ds),
        "n_train": len(tr),
        "n_val": len(split["val"]),
        "n_test": len(split["test"]),
        "n_params": n_params(net),
        "best_epoch": best[1],
        "val_loss": best[0],
        "test_loss": pair_loss(policy, x_std, labels, tc, tg),
        "val_pose_from_image_cm": _pose_error_cm(
            net, x_std[split["val"]], p_raw[split["val"]], p_mean, p_std
        ),
        "mean_predictor_val_loss": mean_loss,
        "history": history,
        "seconds": round(time.perf_counter() - t0, 1),
        "split_test": ds.index[split["test"]].tolist(),
        "test_actuations": np.round(ds.applied[split["test"]], 5).tolist(),
        "init": (init.info.get("scene"), init.info.get("date")) if init is not None else None,
    } | (meta or {})
    return policy


__all__ = ["Img2ActPolicy", "TrainConfig", "train_img2act"]
