"""The Img2Act CNN: a shared convolutional encoder for the current and the goal image, their
features concatenated, and an MLP head to the nine normalised actuations.

    rgb (B, 3, 60, 80) in [0, 1] -> 4 x [conv 3x3 stride 2, BN-free, SiLU] -> (B, 64, 4, 5)
    -> flatten -> Linear(1280, feat)   for each image;  [f_cur, f_goal] -> MLP -> (B, 9)
"""

from __future__ import annotations

import itertools

import torch
from torch import Tensor, nn


class Img2ActNet(nn.Module):
    def __init__(self, feat: int = 128, hidden: int = 256, hw: tuple[int, int] = (60, 80)) -> None:
        super().__init__()
        chans = (3, 16, 32, 64, 64)
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise(chans):
            layers += [nn.Conv2d(a, b, 3, stride=2, padding=1), nn.SiLU()]
        self.conv = nn.Sequential(*layers)
        with torch.no_grad():
            n = self.conv(torch.zeros(1, 3, *hw)).numel()
        self.proj = nn.Linear(n, feat)
        self.head = nn.Sequential(
            nn.Linear(2 * feat, hidden),
            nn.SiLU(),
            nn.Linear(hidden, hidden),
            nn.SiLU(),
            nn.Linear(hidden, 9),
        )

    def encode(self, x: Tensor) -> Tensor:
        return self.proj(self.conv(x).flatten(1))

    def forward(self, cur: Tensor, goal: Tensor) -> Tensor:
        return self.head(torch.cat([self.encode(cur), self.encode(goal)], dim=1))


def to_tensor(rgb: object) -> Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float in [0, 1]."""
    t = torch.as_tensor(rgb)
    return t.permute(0, 3, 1, 2).float() / 255.0
