"""The region classifier: a small CNN that names what a colour region shows, shipped as a small
file whose report (the .json beside it) lists the categories it knows and the colour bands it
was trained on; "other" is everything else the colour segmentation proposes (leaves, wood,
walls, fabric, supports, pots).

Two are shipped. `WEIGHTS` (the default) knows six categories and was fitted to rendered views
of the built-in scenes in the chromatic bands. `GENERATED_WEIGHTS` knows the 31 categories of
the scene generator in every band and was trained on its train split only
(`python -m workers.perception.detection.train`); docs/PERCEPTION.md says where each stands."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from hyreach.errors import ConfigError
from workers.perception.detection.regions import CROP
from workers.perception.detection.vocabulary import BANDS

CLASSES = (  # what `detection.train` trains: the generator's categories and "other"
    "apple", "ball", "banana", "book", "bottle", "box", "brick", "can", "candle", "carrot",
    "coaster", "cube", "cucumber", "cup", "dice", "eggplant", "jar", "lemon", "marker", "mug",
    "onion", "orange", "peach", "plate", "plum", "potato", "puck", "sponge", "tennis ball",
    "tomato", "zucchini", "other",
)  # fmt: skip
WEIGHTS = Path(__file__).with_name("weights") / "regions.pt"
GENERATED_WEIGHTS = WEIGHTS.with_name("regions_generated.pt")


class RegionNet(nn.Module):
    """(B, 4, 32, 32) crops (RGB + mask) -> (B, len(classes)) logits; `bands` are the colour
    bands of the regions it was trained on (it has no word for the others), `cut_large` whether
    its regions included pieces of too-large ones (`regions.propose`)."""

    def __init__(
        self,
        width: int = 24,
        classes: tuple[str, ...] = CLASSES,
        bands: tuple[str, ...] = tuple(BANDS),
        cut_large: bool = False,
    ) -> None:
        super().__init__()
        self.width = width
        self.classes = classes
        self.bands = bands
        self.cut_large = cut_large

        def block(i: int, o: int) -> nn.Sequential:
            return nn.Sequential(
                nn.Conv2d(i, o, 3, padding=1), nn.BatchNorm2d(o), nn.ReLU(), nn.MaxPool2d(2)
            )

        self.features = nn.Sequential(
            block(4, width), block(width, 2 * width), block(2 * width, 4 * width)
        )
        self.head = nn.Sequential(
            nn.Flatten(), nn.Dropout(0.2), nn.Linear(4 * width * (CROP // 8) ** 2, len(classes))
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
    report = Path(path).with_suffix(".json")
    if not report.exists():
        raise ConfigError(f"region classifier report {report} (its classes and bands) not found")
    meta = json.loads(report.read_text())
    state = torch.load(path, map_location="cpu", weights_only=True)
    net = RegionNet(
        int(state.pop("_width").item()),
        tuple(meta["classes"]),
        tuple(meta["bands"]),
        bool(meta.get("cut_large", False)),
    )
    net.load_state_dict(state)
    net.eval()
    return net


def classify(crops: NDArray[np.float32], net: RegionNet | None = None) -> NDArray[np.float32]:
    """Class probabilities (N, len(net.classes)) for crops (N, 4, CROP, CROP)."""
    net = net or load_classifier()
    if len(crops) == 0:
        return np.zeros((0, len(net.classes)), np.float32)
    with torch.inference_mode():
        logits = net(torch.from_numpy(np.ascontiguousarray(crops, dtype=np.float32)))
        return torch.softmax(logits, dim=1).numpy()
