"""The Img2Act CNN: one convolutional encoder shared by the current and the goal image (a
Siamese pair), their features fused, and an MLP head to the nine normalised actuations.

    rgb (B, 3, h, w), standardised per channel
      -> conv 5x5 s2 (c0) -> 3 x [conv 3x3 s2] (c1..c3), each + BatchNorm + SiLU
      -> conv 1x1 to `reduce` channels -> flatten (keeps where things are in the view:
         the tip pose is in the layout, so no global pooling) -> Linear(., feat)
    head([f_cur, f_goal, f_goal - f_cur]) -> Linear/SiLU x 2 (+ dropout) -> (B, 9) in ~[-1, 1]
    pose_head(f) -> (B, 9) standardised tip pose of that image (training-only auxiliary
    target, `TrainConfig.aux_pose_weight`; unused at inference)

At 60x80 input the default has about 0.44 M parameters; checkpoints store them as float16
(about 0.9 MB)."""

from __future__ import annotations

import itertools

import torch
from pydantic import BaseModel, ConfigDict, Field
from torch import Tensor, nn


class NetConfig(BaseModel):
    """The CNN's shape (stored in checkpoints)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    hw: tuple[int, int] = (60, 80)
    channels: tuple[int, int, int, int] = (32, 64, 96, 128)
    reduce: int = Field(32, gt=0)
    feat: int = Field(128, gt=0)
    hidden: int = Field(256, gt=0)
    dropout: float = Field(0.1, ge=0, lt=1)
    goal_only: bool = Field(False, description="ablation: the head ignores the current image")


def _block(a: int, b: int, k: int) -> list[nn.Module]:
    return [nn.Conv2d(a, b, k, stride=2, padding=k // 2, bias=False), nn.BatchNorm2d(b), nn.SiLU()]


class Img2ActNet(nn.Module):
    def __init__(self, config: NetConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or NetConfig()
        layers = _block(3, cfg.channels[0], 5)
        for a, b in itertools.pairwise(cfg.channels):
            layers += _block(a, b, 3)
        layers += [nn.Conv2d(cfg.channels[-1], cfg.reduce, 1), nn.SiLU()]
        self.conv = nn.Sequential(*layers)
        with torch.no_grad():
            n = self.conv(torch.zeros(1, 3, *cfg.hw)).numel()
        self.proj = nn.Linear(n, cfg.feat)
        self.head = nn.Sequential(
            nn.Linear(3 * cfg.feat, cfg.hidden),
            nn.SiLU(),
            nn.Dropout(cfg.dropout),
            nn.Linear(cfg.hidden, cfg.hidden),
            nn.SiLU(),
            nn.Linear(cfg.hidden, 9),
        )
        # training-only auxiliary head: the image's tip pose (position + 6-D rotation)
        self.pose_head = nn.Linear(cfg.feat, 9)

    def encode(self, x: Tensor) -> Tensor:
        """(B, 3, h, w) standardised images -> (B, feat)."""
        return self.proj(self.conv(x).flatten(1))

    def fuse(self, f_cur: Tensor, f_goal: Tensor) -> Tensor:
        """Encoded (B, feat) current and goal -> (B, 9) normalised actuations."""
        if self.config.goal_only:
            f_cur = torch.zeros_like(f_cur)
        return self.head(torch.cat([f_cur, f_goal, f_goal - f_cur], dim=1))

    def forward(self, cur: Tensor, goal: Tensor) -> Tensor:
        return self.fuse(self.encode(cur), self.encode(goal))


def to_tensor(rgb: object) -> Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float in [0, 1]."""
    t = torch.as_tensor(rgb)
    return t.permute(0, 3, 1, 2).float() / 255.0


def n_params(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())
