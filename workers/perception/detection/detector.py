"""Open-vocabulary goal detection in one RGB image.

The `Detector` protocol: `detect(image, query) -> detections` (box, mask, score, label). The
default `ColourShapeDetector` reads the query into colour bands and a category
(`detection.query`), proposes the connected regions of those bands (`detection.regions`), and
names each with the shipped region classifier (`detection.classifier`). A category the
classifier knows is scored by its probability; one it does not know by how well the region's
silhouette fits the category's shape (round, elongated, box, cylinder), discounted by the
chance that the region is something else the classifier knows. Nothing is fetched at run time;
a larger learned detector can replace it behind the same protocol.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from workers.perception.detection.classifier import CLASSES, classify
from workers.perception.detection.query import GoalQuery, parse_query
from workers.perception.detection.regions import propose
from workers.perception.detection.vocabulary import CATEGORIES, CHROMATIC, Shape


@dataclass(frozen=True)
class Detection2D:
    """`box` (x0, y0, x1, y1) px, `mask` (H, W) bool, `score` in [0, 1], the `band` it was found
    in, and its silhouette `features`."""

    box: tuple[int, int, int, int]
    mask: NDArray[np.bool_]
    score: float
    label: str
    band: str
    features: dict[str, float] = field(default_factory=dict)

    @property
    def area(self) -> int:
        return int(self.mask.sum())


class Detector(Protocol):
    """`detect(image (H, W, 3) uint8 RGB, query text or parsed query)` -> detections, best
    first; an object that is not in the image yields none."""

    name: str

    def detect(self, image: np.ndarray, query: str | GoalQuery) -> list[Detection2D]: ...


def _sig(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-max(-30.0, min(30.0, x))))


def shape_likelihood(shape: Shape, f: dict[str, float]) -> float:
    """How well the features fit a shape class, in [0, 1]."""
    circ, elong, sol = f["circularity"], f["elongation"], f["solidity"]
    if shape == "round":
        return _sig((circ - 0.8) / 0.03) * _sig((1.45 - elong) / 0.1) * _sig((sol - 0.82) / 0.04)
    if shape == "elongated":
        return _sig((elong - 2.2) / 0.25) * _sig((sol - 0.8) / 0.04)
    if shape == "box":
        return (
            _sig((sol - 0.88) / 0.03)
            * _sig((2.0 - elong) / 0.2)
            * _sig((0.9 - circ) / 0.03)
            * _sig((f["rect_fill"] - 0.72) / 0.04)
        )
    if shape == "cylinder":
        return _sig((sol - 0.88) / 0.03) * _sig((2.8 - elong) / 0.25) * _sig((circ - 0.7) / 0.04)
    return _sig((sol - 0.7) / 0.05)


TRAINED_SHAPES: dict[str, Shape] = {
    "apple": "round",
    "orange": "round",
    "pear": "round",
    "banana": "elongated",
    "mug": "cylinder",
    "cube": "box",
}
FRUIT = ("apple", "orange", "pear", "banana")


def category_score(
    category: str | None, shape: Shape, band: str, p: dict[str, float], f: dict[str, float]
) -> float:
    """How much a region of colour `band` with class probabilities `p` and silhouette features
    `f` looks like the asked category: the classifier's word for a category it knows; for one it
    does not, the chance that it is a known thing of the same shape that comes in this colour
    (an orange is a ball; a green leaf is no banana), or the silhouette's fit to the category's
    shape discounted by the chance that the region is something else it knows or background,
    whichever is larger. Brown, white, grey and black regions score 0: by colour they cannot
    be told from the tables, walls and metal around them, and the classifier never saw them."""
    if band not in CHROMATIC:
        return 0.0
    if category in TRAINED_SHAPES:
        return p[category]
    if category == "fruit":
        return sum(p[c] for c in FRUIT)
    if category in (None, "object"):
        return 1.0 - p["other"]
    alike = sum(
        v for c, v in p.items() if TRAINED_SHAPES.get(c) == shape and band in CATEGORIES[c].colours
    )
    elsewhere = sum(v for c, v in p.items() if c in TRAINED_SHAPES and TRAINED_SHAPES[c] != shape)
    return max(alike, shape_likelihood(shape, f) * max(0.0, 1.0 - p["other"] - elsewhere))


@dataclass
class ColourShapeDetector:
    """Colour-band regions named by the region classifier (see the module docstring); regions
    smaller than `min_area` px or larger than `max_fraction` of the image are not objects;
    `threshold` is the lowest reported score."""

    min_area: int = 40
    max_fraction: float = 0.3
    threshold: float = 0.5
    name: str = "colour-shape"

    def detect(self, image: np.ndarray, query: str | GoalQuery) -> list[Detection2D]:
        q = parse_query(query) if isinstance(query, str) else query
        if q.unknown:
            return []  # it names something this detector does not know: report nothing
        regions = propose(image, q.search_bands, self.min_area, self.max_fraction)
        if not regions:
            return []
        probs = classify(np.stack([r.crop for r in regions]))
        shape = q.spec.shape
        out: list[Detection2D] = []
        for r, pr in zip(regions, probs, strict=True):
            p = dict(zip(CLASSES, (float(v) for v in pr), strict=True))
            score = category_score(q.category, shape, r.band, p, r.features)
            if score >= self.threshold:
                out.append(Detection2D(r.box, r.mask, score, q.label, r.band, r.features))
        out.sort(key=lambda d: -d.score)
        return out
