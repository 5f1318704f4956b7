"""Open-vocabulary goal detection in one RGB image.

The `Detector` protocol: `detect(image, query) -> detections` (box, mask, score, label). The
default `ColourShapeDetector` reads the query into colour bands and a category
(`detection.query`), proposes the connected regions of those bands (`detection.regions`), and
names each with a shipped region classifier (`detection.classifier`: by default the one fitted
to the built-in scenes; `weights` picks another, e.g. the generated-split one). A category the
classifier knows is scored by its probability; one it does not know by the chance that the
region is a known thing of the category's shape (round, elongated, box, cylinder, disc).
Nothing is fetched at run time; a larger learned detector can replace it
behind the same protocol.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from workers.perception.detection.classifier import WEIGHTS, classify, load_classifier
from workers.perception.detection.query import GoalQuery, parse_query
from workers.perception.detection.regions import propose
from workers.perception.detection.vocabulary import CATEGORIES, FRUIT, Shape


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


def category_score(
    category: str | None, shape: Shape, band: str, p: dict[str, float], bands: tuple[str, ...]
) -> float:
    """How much a region of colour `band` with class probabilities `p` and silhouette features
    `f` looks like the asked category: the classifier's word for a category it was trained on;
    the summed chance of its members for a group ("fruit") or of anything but background for
    "object"; for a category it was not trained on (a pear, a grape), the chance that the region
    is a trained thing of the same shape (a pear looks more like an apple than like a can).
    A region of a band the classifier was not trained on (`bands`) scores 0: it has no word
    for what such regions show."""
    if band not in bands:
        return 0.0
    if category in p and category != "other":
        return p[category]
    if category == "fruit":
        return sum(p[c] for c in FRUIT if c in p)
    if category in (None, "object"):
        return 1.0 - p["other"]
    return sum(v for c, v in p.items() if c in CATEGORIES and CATEGORIES[c].shape == shape)


@dataclass
class ColourShapeDetector:
    """Colour-band regions named by the region classifier (see the module docstring); regions
    smaller than `min_area` px or larger than `max_fraction` of the image are not objects;
    `threshold` is the lowest reported score; `weights` the classifier's file."""

    min_area: int = 40
    max_fraction: float = 0.3
    threshold: float = 0.5
    name: str = "colour-shape"
    weights: str = str(WEIGHTS)

    def detect(self, image: np.ndarray, query: str | GoalQuery) -> list[Detection2D]:
        q = parse_query(query) if isinstance(query, str) else query
        if q.unknown:
            return []  # it names something this detector does not know: report nothing
        net = load_classifier(self.weights)
        regions = propose(
            image, q.search_bands, self.min_area, self.max_fraction, cut_large=net.cut_large
        )
        if not regions:
            return []
        probs = classify(np.stack([r.crop for r in regions]), net)
        shape = q.spec.shape
        out: list[Detection2D] = []
        for r, pr in zip(regions, probs, strict=True):
            p = dict(zip(net.classes, (float(v) for v in pr), strict=True))
            score = category_score(q.category, shape, r.band, p, net.bands)
            if score >= self.threshold:
                out.append(Detection2D(r.box, r.mask, score, q.label, r.band, r.features))
        out.sort(key=lambda d: -d.score)
        return out
