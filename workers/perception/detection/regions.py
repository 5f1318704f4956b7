"""Region proposals: connected regions of one colour band, with their silhouette features and a
fixed-size crop for the region classifier."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from workers.perception.detection.vocabulary import BANDS, ColourBand

CROP = 32  # px, the classifier's input side


@dataclass(frozen=True)
class Region:
    """A connected region of `band`: `box` (x0, y0, x1, y1) px, `mask` (H, W) bool, silhouette
    `features`, and `crop` (4, CROP, CROP) float32 (RGB in 0..1 and the region's mask)."""

    band: str
    box: tuple[int, int, int, int]
    mask: NDArray[np.bool_]
    features: dict[str, float]
    crop: NDArray[np.float32]

    @property
    def area(self) -> int:
        return int(self.mask.sum())


def to_hsv(image: np.ndarray) -> NDArray[np.float32]:
    """HSV (H, W, 3): hue in degrees, saturation and value in 0..1."""
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV_FULL).astype(np.float32)
    hsv[..., 0] *= 360.0 / 256.0
    hsv[..., 1:] /= 255.0
    return hsv


def band_mask(hsv: NDArray[np.float32], band: ColourBand) -> NDArray[np.bool_]:
    """Pixels of a colour band."""
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    d = np.abs(h - band.hue)
    d = np.minimum(d, 360.0 - d)
    return (
        (d <= band.half_width)
        & (s >= band.min_saturation)
        & (s <= band.max_saturation)
        & (v >= band.min_value)
        & (v <= band.max_value)
    )


def silhouette_features(mask: np.ndarray) -> dict[str, float]:
    """Shape descriptors of one region: `circularity` of its convex hull (1 for a disc),
    `elongation` (major / minor axis from second moments), `solidity` (area / hull area),
    `corners` (vertices of the simplified hull) and `rect_fill` (area / min-area rectangle)."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    c = max(contours, key=cv2.contourArea)
    hull = cv2.convexHull(c)
    area = float(mask.sum())
    hull_area = max(float(cv2.contourArea(hull)), 1.0)
    perim = max(float(cv2.arcLength(hull, True)), 1.0)
    m = cv2.moments(mask, binaryImage=True)
    mu20, mu02, mu11 = m["mu20"], m["mu02"], m["mu11"]
    common = math.sqrt(max(0.0, 4 * mu11**2 + (mu20 - mu02) ** 2))
    lam1 = (mu20 + mu02 + common) / 2
    lam2 = max((mu20 + mu02 - common) / 2, 1e-9)
    poly = cv2.approxPolyDP(hull, 0.045 * perim, True)
    (_, (rw, rh), _) = cv2.minAreaRect(c)
    return {
        "circularity": 4 * math.pi * hull_area / perim**2,
        "elongation": math.sqrt(lam1 / lam2),
        "solidity": min(1.0, area / hull_area),
        "corners": float(len(poly)),
        "rect_fill": min(1.0, area / max(rw * rh, 1.0)),
    }


def crop_region(
    image: np.ndarray, mask: NDArray[np.bool_], box: tuple[int, int, int, int]
) -> NDArray[np.float32]:
    """The square crop (4, CROP, CROP) around a region: its box grown by a quarter, RGB and mask."""
    x0, y0, x1, y1 = box
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    half = max(x1 - x0, y1 - y0) * 0.625 + 2
    src = np.array(
        [[cx - half, cy - half], [cx + half, cy - half], [cx - half, cy + half]], np.float32
    )
    dst = np.array([[0, 0], [CROP, 0], [0, CROP]], np.float32)
    A = cv2.getAffineTransform(src, dst)
    rgb = cv2.warpAffine(image, A, (CROP, CROP), flags=cv2.INTER_AREA, borderValue=(0, 0, 0))
    m = cv2.warpAffine(mask.astype(np.uint8) * 255, A, (CROP, CROP), flags=cv2.INTER_AREA)
    out = np.concatenate(
        [rgb.astype(np.float32) / 255.0, m[..., None].astype(np.float32) / 255.0], axis=-1
    )
    return np.ascontiguousarray(out.transpose(2, 0, 1))


EDGE_LOW, EDGE_HIGH = 40, 100  # Canny thresholds (grey levels) that cut a too-large region


def _edges(image: np.ndarray) -> NDArray[np.bool_]:
    """Intensity edges (H, W), thickened by a pixel: where a too-large region is cut."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    e = cv2.Canny(grey, EDGE_LOW, EDGE_HIGH)
    return cv2.dilate(e, np.ones((3, 3), np.uint8)) > 0


def _parts(
    component: NDArray[np.bool_], edges: NDArray[np.bool_], min_area: int, max_area: float
) -> list[NDArray[np.bool_]]:
    """A region too large to be one object (an object of the table's or the wall's colour
    joined to it) cut along the image's edges: the pieces of object size, each grown back by a
    pixel into the region."""
    cut = (component & ~edges).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(cut, connectivity=4)
    kernel = np.ones((3, 3), np.uint8)
    out = []
    for k in range(1, n):
        if min_area <= stats[k, cv2.CC_STAT_AREA] <= max_area:
            grown = cv2.dilate((labels == k).astype(np.uint8), kernel) > 0
            out.append(grown & component)
    return out


def propose(
    image: np.ndarray,
    bands: tuple[str, ...],
    min_area: int = 40,
    max_fraction: float = 0.3,
    hsv: NDArray[np.float32] | None = None,
    cut_large: bool = False,
) -> list[Region]:
    """Connected regions of each band (opened and closed with a 3 x 3 kernel), between
    `min_area` px and `max_fraction` of the image; with `cut_large`, a larger one is cut along
    the image's edges into pieces of that size (`_parts`), else dropped."""
    hsv = to_hsv(image) if hsv is None else hsv
    H, W = image.shape[:2]
    kernel = np.ones((3, 3), np.uint8)
    edges: NDArray[np.bool_] | None = None
    out: list[Region] = []
    for band_name in bands:
        raw = band_mask(hsv, BANDS[band_name]).astype(np.uint8)
        m = cv2.morphologyEx(cv2.morphologyEx(raw, cv2.MORPH_OPEN, kernel), cv2.MORPH_CLOSE, kernel)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        for k in range(1, n):
            area = int(stats[k, cv2.CC_STAT_AREA])
            if area < min_area:
                continue
            if area <= max_fraction * H * W:
                masks = [labels == k]
            elif not cut_large:
                continue
            else:
                edges = _edges(image) if edges is None else edges
                masks = _parts(labels == k, edges, min_area, max_fraction * H * W)
            for mask in masks:
                out.append(_region(image, band_name, mask))
    return out


def _region(image: np.ndarray, band: str, mask: NDArray[np.bool_]) -> Region:
    ys, xs = np.nonzero(mask)
    x0, y0, x1, y1 = int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1
    crop = mask[y0:y1, x0:x1].astype(np.uint8)
    feats = silhouette_features(np.pad(crop, 1))
    box = (x0, y0, x1, y1)
    return Region(band, box, mask, feats, crop_region(image, mask, box))
