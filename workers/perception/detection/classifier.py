"""The region classifier: a small CNN that names what a colour region shows, trained on
rendered views of the built-in scenes (`python -m workers.perception.detection.train`) and
shipped as a small file. It knows the categories in `CLASSES`; "other" is everything else the
colour segmentation proposes (leaves, wood, walls, fabric, pots)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from hyreach.errors import ConfigError
from workers.perception.detection.regions import CROP

CLASSES = ("apple", "orange", "pear", "banana", "mug", "cube", "other")
WEIGHTS = Path(__file__).with_name("weights") / "regions.pt"


class RegionNet(nn.Module):
    """(B, 4, 32, 32) crops (RGB + mask) -> (B, len(CLASSES)) logits."""

    def __init__(self, width: int = 24) -> None:
        super().__init__()
        self.width = width

        def block(i: int, o: int) -> nn.Sequential:
            return nn.Sequential(
                nn.Conv2d(i, o, 3, padding=1), nn.BatchNorm2d(o), nn.ReLU(), nn.MaxPool2d(2)
            )

        self.features = nn.Sequential(
            block(4, width), block(width, 2 * width), block(2 * width, 4 * width)
        )
        self.head = nn.Sequential(
            nn.Flatten(), nn.Dropout(0.2), nn.Linear(4 * width * (CROP // 8) ** 2, len(CLASSES))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


@lru_cache(maxsize=4)
def load_classifier(path: str = str(WEIGHTS)) -> RegionNet:
    """The trained classifier (cached per path), in eval mode on the CPU."""
    if not Path(path).exists():
        raise ConfigError(
            f"region classifier weights not found at {path}; "
            "train them with `python -m workers.perception.detection.train`"
        )
    state = torch.load(path, map_location="cpu", weights_only=True)
    net = RegionNet(int(state.pop("_width").item()))
    net.load_state_dict(state)
    net.eval()
    return net


def classify(crops: NDArray[np.float32], net: RegionNet | None = None) -> NDArray[np.float32]:
    """Class probabilities (N, len(CLASSES)) for crops (N, 4, CROP, CROP)."""
    if len(crops) == 0:
        return np.zeros((0, len(CLASSES)), np.float32)
    net = net or load_classifier()
    with torch.inference_mode():
        logits = net(torch.from_numpy(np.ascontiguousarray(crops, dtype=np.float32)))
        return torch.softmax(logits, dim=1).numpy()
