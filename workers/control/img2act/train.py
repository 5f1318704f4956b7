"""Training Img2Act per scene: pairs (current image, goal image) -> the goal's actuation, MSE on
normalised actuations, as the pose controller (same pair formation, seeded, deterministic)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from hyreach.se3 import Array
from workers.control.img2act.data import ImageDataset
from workers.control.img2act.model import Img2ActNet, to_tensor
from workers.control.pairs import PairSampler, split_rows


@dataclass
class Img2ActPolicy:
    """Trained Img2Act with its output range (9,); `predict` gives raw actuations (rad, kPa),
    to be passed through the `SafetyFilter` like every network output."""

    net: Img2ActNet
    u_lo: Array
    u_hi: Array
    info: dict[str, Any] = field(default_factory=dict)

    @torch.inference_mode()
    def predict(self, rgb_cur: np.ndarray, rgb_goal: np.ndarray) -> Array:
        """(h, w, 3) uint8 current and goal images -> (9,) actuations."""
        self.net.eval()
        y = self.net(to_tensor(rgb_cur[None]), to_tensor(rgb_goal[None]))[0].numpy()
        return self.u_lo + 0.5 * (y.astype(float) + 1.0) * (self.u_hi - self.u_lo)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "state_dict": self.net.state_dict(),
                "u_lo": torch.as_tensor(self.u_lo),
                "u_hi": torch.as_tensor(self.u_hi),
                "info": self.info,
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> Img2ActPolicy:
        data = torch.load(path, map_location="cpu", weights_only=True)
        net = Img2ActNet()
        net.load_state_dict(data["state_dict"])
        return cls(net, data["u_lo"].numpy(), data["u_hi"].numpy(), data["info"])


def train_img2act(
    ds: ImageDataset,
    u_lo: Array,
    u_hi: Array,
    epochs: int = 10,
    batch_size: int = 128,
    lr: float = 1e-3,
    seed: int = 0,
    threads: int = 1,
    init: Img2ActPolicy | None = None,
    log: TextIO = sys.stdout,
) -> Img2ActPolicy:
    """Train (or fine-tune `init`) on the usable rows of `ds`."""
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(threads)
    rng = np.random.default_rng(seed)
    ds = ds.subset(ds.usable())
    u_norm = 2.0 * (ds.applied - u_lo) / (u_hi - u_lo) - 1.0
    split = split_rows(len(ds), seed, val=0.1, test=0.1)
    sampler = PairSampler.build(u_norm, split["train"], split["train"], 16, 3, 2)
    val = PairSampler.build(u_norm, split["val"], split["train"], 16, 3, 2)
    vc, vg = val.draw(np.random.default_rng(seed + 2))
    images = to_tensor(ds.rgb)
    labels = torch.as_tensor(u_norm, dtype=torch.float32)
    net = init.net if init is not None else Img2ActNet()
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-5)
    history = []
    best: tuple[float, int, dict[str, torch.Tensor]] = (float("inf"), 0, {})
    t0 = time.perf_counter()
    for epoch in range(epochs):
        cur, goal = sampler.draw(rng)
        order = rng.permutation(len(cur))
        net.train()
        total = 0.0
        for b in range(0, len(order), batch_size):
            i = order[b : b + batch_size]
            loss = torch.mean(
                torch.sum((net(images[cur[i]], images[goal[i]]) - labels[goal[i]]) ** 2, 1)
            )
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(i)
        net.eval()
        with torch.no_grad():
            v = float(torch.mean(torch.sum((net(images[vc], images[vg]) - labels[vg]) ** 2, 1)))
        history.append({"epoch": epoch + 1, "train_loss": total / len(order), "val_loss": v})
        if v < best[0]:
            best = (v, epoch + 1, {k: x.detach().clone() for k, x in net.state_dict().items()})
        print(
            f"[img2act train] epoch {epoch + 1} train {total / len(order):.4f} val {v:.4f} "
            f"{time.perf_counter() - t0:.0f} s",
            file=log,
            flush=True,
        )
    info = {
        "history": history,
        "seconds": time.perf_counter() - t0,
        "n_usable": len(ds),
        "split_test": ds.index[split["test"]].tolist(),
    }
    return Img2ActPolicy(net, np.asarray(u_lo, float), np.asarray(u_hi, float), info)
