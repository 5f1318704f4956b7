"""Goal finding: detect the query in every view, locate it in 3-D, and give the planner its
approach candidates at two stand-offs (one for SR@2cm, one for touch)."""

from __future__ import annotations

import time

import numpy as np

from hyreach.approach import approach_candidates
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.detection.detector import ColourShapeDetector, Detection2D, Detector
from workers.perception.detection.query import parse_query
from workers.perception.localise import Located, locate, ray_hint
from workers.perception.messages import (
    AMBIGUOUS_SHARE,
    MAX_SURFACE_POINTS,
    Detection,
    DetectionReply,
    Target,
)

NEAR_STANDOFF = 0.01  # m off the surface: well inside SR@2cm with the object in view
TOUCH_STANDOFF = -0.004  # m: slightly into the estimated surface, so the soft tip touches


def surface_sample(points: Array, n: int = MAX_SURFACE_POINTS) -> Array:
    """Up to `n` of an object's points (M, 3) m, spread over it: one per cell of the finest
    cubic grid (2 to 16 mm) with at most 2 `n` cells occupied, then every k-th of those
    (deterministic; a few millimetres apart on a fruit-sized object)."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) <= n:
        return pts
    for cell in (0.002, 0.003, 0.004, 0.006, 0.008, 0.012, 0.016):
        _, first = np.unique(np.floor(pts / cell).astype(np.int64), axis=0, return_index=True)
        if len(first) <= 2 * n:
            break
    kept = pts[np.sort(first)]
    return kept[:: max(1, int(np.ceil(len(kept) / n)))][:n]


def upright_half_height(t: Located) -> float | None:
    """The located object's half height (m) when it is upright, within what a goal message
    carries (0, 0.5]; None otherwise."""
    h = t.half_height
    return None if h is None or not np.isfinite(h) or h <= 0 else float(min(h, 0.5))


def find_goal(
    query: str,
    views: list[CameraView],
    cloud: PointCloud,
    grid: OccupancyGrid,
    detector: Detector | None = None,
    candidates: int = 4,
    towards: Array | None = None,
) -> tuple[DetectionReply, list[list[Detection2D]]]:
    """The detection reply (found or not, target, candidates, the runner-up and the margin to
    it) and the raw per-view detections (with masks, for pictures)."""
    t0 = time.perf_counter()
    q = parse_query(query)
    det = detector or ColourShapeDetector()
    per_view = [det.detect(v.rgb, q) for v in views]
    t1 = time.perf_counter()
    found = locate(q, views, per_view, cloud)
    t2 = time.perf_counter()
    flat = [
        Detection(view=i, box=d.box, score=round(d.score, 4), label=d.label, area_px=d.area)
        for i, ds in enumerate(per_view)
        for d in ds
    ]
    timings = {"detect_s": t1 - t0, "locate_s": t2 - t1}
    if not found:
        seen = max(
            ((d.score, i, d) for i, ds in enumerate(per_view) for d in ds),
            default=None,
            key=lambda x: x[0],
        )
        hint = None if seen is None else ray_hint(views[seen[1]], seen[2])
        reply = DetectionReply(
            found=False,
            query=query,
            label=q.label,
            detections=flat,
            hint=None if hint is None else tuple(float(x) for x in hint),
            timings=timings,
        )
        return reply, per_view
    best = found[0]
    toward = np.asarray(towards if towards is not None else (0.0, 0.0, 0.3), dtype=float)
    surface = surface_sample(best.points)
    # a round goal's sphere fit is its surface; any other shape is met where its points are
    shaped = None if q.spec.shape == "round" else surface
    half_height = upright_half_height(best)
    near = approach_candidates(
        grid,
        best.position,
        best.radius,
        toward,
        candidates,
        standoff=NEAR_STANDOFF,
        surface=shaped,
        half_height=half_height,
    )
    touch = approach_candidates(
        grid,
        best.position,
        best.radius,
        toward,
        candidates,
        standoff=TOUCH_STANDOFF,
        surface=shaped,
        half_height=half_height,
    )
    timings["candidates_s"] = time.perf_counter() - t2
    target = _target(q.label, best, surface, per_view)
    second = found[1] if len(found) > 1 else None
    reply = DetectionReply(
        found=True,
        query=query,
        label=q.label,
        target=target,
        candidates=near,
        touch=touch,
        detections=flat,
        hint=None if best.confirmed else target.position,
        runner_up=(
            None if second is None else _target(q.label, second, np.zeros((0, 3)), per_view)
        ),
        margin=None if second is None else round(best.confidence - second.confidence, 4),
        ambiguous=second is not None and second.confidence >= AMBIGUOUS_SHARE * best.confidence,
        timings=timings,
    )
    return reply, per_view


def _target(label: str, t: Located, surface: Array, per_view: list[list[Detection2D]]) -> Target:
    """The message form of a located object, with a sample of its `surface` (M, 3) m and the
    colour bands of its supporting detections (`per_view`: every view's detections)."""
    bands = sorted({per_view[v][i].band for v, i in t.support})
    return Target(
        label=label,
        position=(float(t.position[0]), float(t.position[1]), float(t.position[2])),
        radius=float(t.radius),
        confidence=float(t.confidence),
        n_views=len({v for v, _ in t.support}),
        n_points=len(t.points),
        confirmed=t.confirmed,
        surface=tuple((float(x), float(y), float(z)) for x, y, z in surface),
        bands=tuple(bands),
        half_height=upright_half_height(t),
    )
