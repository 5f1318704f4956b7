"""A trained Img2Act network with what it needs at inference: its input resolution, the image
standardisation, the output range; checkpoint I/O (weights as float16, metadata inside)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hyreach.errors import ConfigError
from hyreach.se3 import Array
from workers.control.img2act.data import downsample, downsample_batch
from workers.control.img2act.model import Img2ActNet, NetConfig, to_tensor

CHECKPOINT_DIR = Path(__file__).parent / "checkpoints"


def checkpoint_path(scene: str) -> Path:
    """The committed per-scene checkpoint, `workers/control/img2act/checkpoints/<scene>.pt`."""
    return CHECKPOINT_DIR / f"{scene}.pt"


@dataclass
class Img2ActPolicy:
    """Trained Img2Act. `predict` gives raw actuations (9,) (rad, kPa), to be passed through the
    `SafetyFilter` like every network output. `img_mean`/`img_std` (3,) standardise [0, 1]
    RGB per channel; `u_lo`/`u_hi` (9,) map the network's [-1, 1] to actuations."""

    net: Img2ActNet
    u_lo: Array
    u_hi: Array
    img_mean: Array = field(default_factory=lambda: np.full(3, 0.5))
    img_std: Array = field(default_factory=lambda: np.full(3, 0.25))
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def hw(self) -> tuple[int, int]:
        return self.net.config.hw

    def images(self, rgb: np.ndarray) -> torch.Tensor:
        """(B, H, W, 3) uint8 at any resolution -> (B, 3, h, w) standardised network input."""
        x = to_tensor(downsample_batch(np.asarray(rgb), self.hw))
        m = torch.as_tensor(self.img_mean, dtype=torch.float32).view(1, 3, 1, 1)
        s = torch.as_tensor(self.img_std, dtype=torch.float32).view(1, 3, 1, 1)
        return (x - m) / s

    def denormalise(self, y: np.ndarray) -> Array:
        return self.u_lo + 0.5 * (np.asarray(y, float) + 1.0) * (self.u_hi - self.u_lo)

    @torch.inference_mode()
    def predict(self, rgb_cur: np.ndarray, rgb_goal: np.ndarray) -> Array:
        """(H, W, 3) uint8 current and goal images (any size; downsampled to `hw`) -> (9,)."""
        self.net.eval()
        cur = downsample(np.asarray(rgb_cur), self.hw)[None]
        goal = downsample(np.asarray(rgb_goal), self.hw)[None]
        return self.denormalise(self.net(self.images(cur), self.images(goal))[0].numpy())

    @torch.inference_mode()
    def predict_batch(self, rgb_cur: np.ndarray, rgb_goal: np.ndarray) -> Array:
        """(B, H, W, 3) uint8 pairs -> (B, 9) actuations."""
        self.net.eval()
        out = [
            self.net(self.images(rgb_cur[b : b + 256]), self.images(rgb_goal[b : b + 256]))
            for b in range(0, len(rgb_cur), 256)
        ]
        return self.denormalise(torch.cat(out).numpy())

    def save(self, path: str | Path) -> Path:
        """Write the checkpoint (float16 weights, float32 buffers, metadata in `info`)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = {
            k: v.half() if v.is_floating_point() and "running" not in k else v
            for k, v in self.net.state_dict().items()
        }
        torch.save(
            {
                "kind": "hyreach img2act",
                "net_config": self.net.config.model_dump(mode="json"),
                "state_dict": state,
                "u_lo": torch.as_tensor(self.u_lo),
                "u_hi": torch.as_tensor(self.u_hi),
                "img_mean": torch.as_tensor(self.img_mean),
                "img_std": torch.as_tensor(self.img_std),
                "info": self.info,
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> Img2ActPolicy:
        """Read a checkpoint written by `save`; `ConfigError` naming what is wrong."""
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"Img2Act checkpoint {path} not found; train one first")
        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # any unreadable file is a config error
            raise ConfigError(f"Img2Act checkpoint {path} is unreadable: {e}") from e
        if not isinstance(data, dict) or data.get("kind") != "hyreach img2act":
            raise ConfigError(f"{path} is not an Img2Act checkpoint (hyreach img2act)")
        net = Img2ActNet(NetConfig(**data["net_config"]))
        net.load_state_dict({k: v.float() if v.is_floating_point() else v
                             for k, v in data["state_dict"].items()})  # fmt: skip
        net.eval()
        return cls(
            net,
            data["u_lo"].numpy().astype(float),
            data["u_hi"].numpy().astype(float),
            data["img_mean"].numpy().astype(float),
            data["img_std"].numpy().astype(float),
            data["info"],
        )
