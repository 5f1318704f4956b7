"""Training the pose-to-actuation network on the collected dataset (the paper's Eq. 3, MSE on
normalised actuations), reproducibly: seeded split, seeded pair draws, seeded initialisation,
deterministic torch kernels, a fixed thread count.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from hyreach.errors import ConfigError
from workers.control.dataset import PoseActDataset
from workers.control.features import InputFormat, build_input
from workers.control.model import NetConfig, Pose2ActNet
from workers.control.normalise import Normaliser
from workers.control.pairs import PairSampler, split_rows


class TrainConfig(BaseModel):
    """Training settings (the paper: batch 2000, learning rate 1e-4, on a GPU)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    input_format: InputFormat = InputFormat.CURRENT_RELATIVE
    width: int = Field(256, gt=0)
    bottleneck: int = Field(96, gt=0)
    n_blocks: int = Field(9, ge=1)
    epochs: int = Field(40, ge=1, description="the weights kept are the best-validation epoch")
    batch_size: int = Field(1024, gt=0)
    lr: float = Field(1e-3, gt=0)
    lr_final: float = Field(1e-5, gt=0)
    weight_decay: float = Field(1e-5, ge=0)
    k_near: int = Field(16, ge=1)
    n_near: int = Field(4, ge=0)
    n_far: int = Field(3, ge=0)
    val_fraction: float = Field(0.1, ge=0, lt=1)
    test_fraction: float = Field(0.1, ge=0, lt=1)
    seed: int = 0
    threads: int = Field(1, ge=1)
    max_minutes: float | None = Field(None, gt=0, description="stop early after this long")

    def net_config(self) -> NetConfig:
        return NetConfig(
            in_dim=self.input_format.dim,
            width=self.width,
            bottleneck=self.bottleneck,
            n_blocks=self.n_blocks,
        )


@dataclass
class TrainResult:
    """A trained network with its normalisation, the split it used and its learning curve."""

    net: Pose2ActNet
    normaliser: Normaliser
    config: TrainConfig
    split: dict[str, np.ndarray]
    history: list[dict[str, float]] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0


class _Pairs:
    """Features and labels of index pairs, computed in torch from the dataset's poses."""

    def __init__(self, ds: PoseActDataset, fmt: InputFormat, norm: Normaliser | None) -> None:
        self.T = torch.as_tensor(ds.T_sensed, dtype=torch.float32)
        self.u = torch.as_tensor(ds.applied, dtype=torch.float32)
        self.fmt = fmt
        self.norm = norm

    def features(self, cur: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        x = build_input(self.fmt, self.T[cur], self.T[goal])
        return self.norm.inputs(x) if self.norm is not None else x

    def labels(self, goal: np.ndarray) -> torch.Tensor:
        assert self.norm is not None
        return self.norm.outputs(self.u[goal])


def train(
    ds: PoseActDataset, config: TrainConfig | None = None, log: TextIO = sys.stdout
) -> TrainResult:
    """Train on the usable rows of `ds`; report train/val loss per epoch to `log`."""
    cfg = config or TrainConfig()
    ds = ds.subset(ds.usable())
    if len(ds) < 20:
        raise ConfigError(f"need at least 20 usable samples to train, got {len(ds)}")
    torch.manual_seed(cfg.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    split = split_rows(len(ds), cfg.seed, cfg.val_fraction, cfg.test_fraction)
    lo, hi = _output_range(ds)
    u_norm = 2.0 * (ds.applied - lo) / (hi - lo) - 1.0
    train_s = PairSampler.build(
        u_norm, split["train"], split["train"], cfg.k_near, cfg.n_near, cfg.n_far
    )
    raw = _Pairs(ds, cfg.input_format, None)
    c0, g0 = train_s.draw(np.random.default_rng(cfg.seed + 1))
    norm = Normaliser.fit(raw.features(c0, g0), lo, hi)
    pairs = _Pairs(ds, cfg.input_format, norm)
    evals = {}
    for name in ("val", "test"):
        if len(split[name]):
            s = PairSampler.build(
                u_norm, split[name], split["train"], cfg.k_near, cfg.n_near, cfg.n_far
            )
            c, g = s.draw(np.random.default_rng(cfg.seed + 2))
            evals[name] = (pairs.features(c, g), pairs.labels(g))
    net = Pose2ActNet(cfg.net_config())
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history: list[dict[str, float]] = []
    best: tuple[float, int, dict[str, torch.Tensor]] = (math.inf, 0, {})
    t0 = time.perf_counter()
    for epoch in range(cfg.epochs):
        lr = cfg.lr_final + 0.5 * (cfg.lr - cfg.lr_final) * (
            1 + math.cos(math.pi * epoch / cfg.epochs)
        )
        for group in opt.param_groups:
            group["lr"] = lr
        cur, goal = train_s.draw(rng)
        order = rng.permutation(len(cur))
        net.train()
        total, count = 0.0, 0
        for b in range(0, len(order), cfg.batch_size):
            idx = order[b : b + cfg.batch_size]
            x, y = pairs.features(cur[idx], goal[idx]), pairs.labels(goal[idx])
            loss = torch.mean(torch.sum((net(x) - y) ** 2, dim=1))  # Eq. 3
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
        row = {"epoch": epoch + 1, "lr": lr, "train_loss": total / count}
        row |= {f"{k}_loss": _loss(net, *v) for k, v in evals.items() if k == "val"}
        row["seconds"] = round(time.perf_counter() - t0, 2)
        history.append(row)
        if row.get("val_loss", -math.inf) < best[0] or "val_loss" not in row:
            state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            best = (row.get("val_loss", math.inf), epoch + 1, state)
        print(
            "[train] "
            + " ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
            ),
            file=log,
            flush=True,
        )
        if cfg.max_minutes is not None and row["seconds"] > 60 * cfg.max_minutes:
            break
    net.load_state_dict(best[2])  # model selection: the epoch with the lowest validation loss
    net.eval()
    metrics: dict[str, Any] = {"best_epoch": best[1]}
    metrics |= {k + "_loss": _loss(net, *v) for k, v in evals.items()}
    metrics |= {
        f"{k}_rmse_per_actuation": _rmse_physical(net, norm, *v).tolist() for k, v in evals.items()
    }
    metrics["n_usable"] = len(ds)
    metrics["n_params"] = net.n_params()
    sweep_split = {k: ds.index[v] for k, v in split.items()}
    return TrainResult(
        net, norm, cfg, sweep_split, history, metrics, seconds=time.perf_counter() - t0
    )


def _output_range(ds: PoseActDataset) -> tuple[np.ndarray, np.ndarray]:
    """Per-actuation normalisation range (9,): the sweep's bounds from the metadata, else the
    data's own range."""
    if "actuation_lower" in ds.meta and "actuation_upper" in ds.meta:
        lo = np.asarray(ds.meta["actuation_lower"], dtype=float)
        hi = np.asarray(ds.meta["actuation_upper"], dtype=float)
    else:
        lo, hi = ds.applied.min(0), ds.applied.max(0)
    return lo, np.maximum(hi, lo + 1e-6)


@torch.no_grad()
def _loss(net: Pose2ActNet, x: torch.Tensor, y: torch.Tensor) -> float:
    was = net.training
    net.eval()
    out = float(torch.mean(torch.sum((net(x) - y) ** 2, dim=1)))
    net.train(was)
    return out


@torch.no_grad()
def _rmse_physical(
    net: Pose2ActNet, norm: Normaliser, x: torch.Tensor, y: torch.Tensor
) -> np.ndarray:
    """RMSE (9,) per actuation in physical units (rad, kPa)."""
    d = norm.denormalise(net(x)) - norm.denormalise(y)
    return torch.sqrt(torch.mean(d**2, dim=0)).numpy().astype(float)
