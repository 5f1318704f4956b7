"""The goal in a tip-camera view taken at the end of a reach: detected, and located from that
one view by its silhouette's size.

A sphere of radius R whose silhouette subtends the angular radius alpha lies R / sin(alpha)
from the camera centre, on the ray through the silhouette's centre (`silhouettes`). Close to
an object its silhouette runs off the image: then the cone of rays is fitted to the mask's
outline away from the image border, which is the object's own edge. Objects that are not round are
located the same way with the radius perception gave them, which places them less exactly.
The close-up detector accepts regions up to the whole image (the default stops at 30 %).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.detection.detector import ColourShapeDetector, Detection2D, Detector
from workers.perception.detection.query import GoalQuery
from workers.perception.detection.regions import propose

BORDER_PX = 2  # outline pixels this close to the image edge are the frame's, not the object's
MIN_ARC_PX = 12  # outline pixels off the border needed to fit a circle to a clipped mask


FILL_FRACTION = 0.25  # of the image: a goal-coloured region this large, undetected, fills the view


def close_up_detector() -> ColourShapeDetector:
    """The goal detector for views at a few centimetres: regions may fill the image."""
    return ColourShapeDetector(max_fraction=1.0)


def colour_fill(
    image: np.ndarray, query: GoalQuery, bands: tuple[str, ...] = ()
) -> Detection2D | None:
    """The largest region of the goal's colour `bands` (those it was found in; the query's
    when empty) when it covers `FILL_FRACTION` of the image or more (score 0, label "colour
    fill"): at a few centimetres the goal fills the view and its crop carries no shape for the
    classifier; None otherwise. (With the query's bands alone, "the cube" takes in every
    colour a cube may have, and a wooden board pressed against the camera fills the view.)"""
    regions = propose(image, bands or query.search_bands, 40, 1.0)
    if not regions:
        return None
    r = max(regions, key=lambda x: x.area)
    if r.area < FILL_FRACTION * image.shape[0] * image.shape[1]:
        return None
    return Detection2D(r.box, r.mask, 0.0, "colour fill", r.band, r.features)


@dataclass(frozen=True)
class Sighting:
    """The goal in one view: the detection's `box` (x0, y0, x1, y1) px, `score`, `area_px`,
    the silhouette's cone (its axis's pixel `centre_px` (u, v), angular radius `radius_deg`;
    fitted to the outline when the mask is `clipped` at the border), the axis's angle to the
    optical axis `off_axis_deg`, and the goal centre `centre_m` (3,) world m it implies for the
    given radius (None without a cone)."""

    view: int
    box: tuple[int, int, int, int]
    score: float
    area_px: int
    clipped: bool
    centre_px: tuple[float, float]
    radius_deg: float
    off_axis_deg: float
    centre_m: Array | None


def _outline(mask: np.ndarray) -> Array:
    """Outline pixels (N, 2) (x, y) of the mask's largest part."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    return np.asarray(max(contours, key=len)[:, 0, :], dtype=float)


def fit_cone(rays: Array) -> tuple[Array, float] | None:
    """The circular cone (unit axis (3,), half-angle rad) through unit rays (N, 3): a sphere's
    silhouette rays all make the same angle with the ray to its centre, so w = axis / cos(angle)
    solves rays @ w = 1 (least squares). None for fewer than 3 rays or a degenerate set."""
    if len(rays) < 3:
        return None
    w, *_ = np.linalg.lstsq(rays, np.ones(len(rays)), rcond=None)
    n = float(np.linalg.norm(w))
    if not np.isfinite(n) or n < 1.0 + 1e-9:
        return None
    return np.asarray(w / n, dtype=float), float(np.arccos(1.0 / n))


def _rays(view: CameraView, px: Array) -> Array:
    """Unit camera-frame rays (N, 3) through pixels (N, 2) (x, y)."""
    h = np.c_[px, np.ones(len(px))] @ np.linalg.inv(view.K).T
    return np.asarray(h / np.linalg.norm(h, axis=1, keepdims=True), dtype=float)


def silhouette_cone(view: CameraView, mask: np.ndarray) -> tuple[Array, float, bool] | None:
    """The silhouette's cone: unit axis (3,) in the camera frame, angular radius (rad), and
    whether the mask is clipped at the image border. An unclipped mask gives its enclosing
    circle's (occluders shrink it least); a clipped one the cone fitted to its outline off the
    border (`fit_cone`; its axis may lie outside the image). None with too little outline."""
    H, W = mask.shape
    ys, xs = np.nonzero(mask)
    if len(xs) < 3:
        return None
    clipped = bool(
        xs.min() < BORDER_PX or ys.min() < BORDER_PX
        or xs.max() >= W - BORDER_PX or ys.max() >= H - BORDER_PX
    )  # fmt: skip
    if not clipped:
        (cx, cy), r = cv2.minEnclosingCircle(np.stack([xs, ys], axis=1).astype(np.float32))
        d, e = _rays(view, np.array([[cx, cy], [cx + r, cy]]))
        return d, float(np.arccos(np.clip(d @ e, -1.0, 1.0))), False
    pts = _outline(mask)
    inner = (
        (pts[:, 0] >= BORDER_PX)
        & (pts[:, 1] >= BORDER_PX)
        & (pts[:, 0] < W - BORDER_PX)
        & (pts[:, 1] < H - BORDER_PX)
    )
    if inner.sum() < MIN_ARC_PX:
        return None
    cone = fit_cone(_rays(view, pts[inner] + 0.5))
    if cone is None:
        return None
    return cone[0], cone[1], True


def centre_from_cone(view: CameraView, axis: Array, alpha: float, radius: float) -> Array:
    """The centre (3,) world m of a sphere of `radius` m seen as the cone (`axis` (3,) unit,
    camera frame; half-angle `alpha` rad) from `view`: radius / sin(alpha) along the axis."""
    distance = radius / max(float(np.sin(alpha)), 1e-6)
    R, o = view.T_world_cam[:3, :3], view.T_world_cam[:3, 3]
    return np.asarray(o + distance * (R @ axis), dtype=float)


def sight_one(view: CameraView, index: int, det: Detection2D, radius: float) -> Sighting:
    """One detection in `view` as a `Sighting` (the goal of `radius` m located from it)."""
    cone = silhouette_cone(view, det.mask)
    if cone is None:
        ys, xs = np.nonzero(det.mask)
        c = (float(xs.mean()), float(ys.mean())) if len(xs) else (0.0, 0.0)
        return Sighting(index, det.box, det.score, det.area, True, c, 0.0, 90.0, None)
    axis, alpha, clipped = cone
    uv = view.K @ (axis / max(float(axis[2]), 1e-6))
    off_axis = float(np.degrees(np.arccos(np.clip(axis[2], -1.0, 1.0))))
    centre = centre_from_cone(view, axis, alpha, radius)
    return Sighting(
        index,
        det.box,
        det.score,
        det.area,
        clipped,
        (float(uv[0]), float(uv[1])),
        float(np.degrees(alpha)),
        off_axis,
        centre,
    )


def sight(
    query: GoalQuery,
    views: list[CameraView],
    radius: float,
    expected: Array | None = None,
    detector: Detector | None = None,
    bands: tuple[str, ...] = (),
) -> list[Sighting | None]:
    """Per view, the goal's sighting or None when it is not detected (nor fills the view in
    its colour `bands`, `colour_fill`). With several
    detections, the one whose located centre lies nearest `expected` (3,) world m (the target
    perception located before) wins, else the best scored."""
    det = detector or close_up_detector()
    out: list[Sighting | None] = []
    for i, view in enumerate(views):
        dets = det.detect(view.rgb, query) or [
            d for d in [colour_fill(view.rgb, query, bands)] if d
        ]
        found = [sight_one(view, i, d, radius) for d in dets]
        if not found:
            out.append(None)
            continue
        if expected is not None and any(s.centre_m is not None for s in found):
            e = np.asarray(expected, float)
            found.sort(
                key=lambda s: (
                    np.inf if s.centre_m is None else float(np.linalg.norm(s.centre_m - e))
                )
            )
        out.append(found[0])
    return out
