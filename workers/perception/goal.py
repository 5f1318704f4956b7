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
from workers.perception.localise import locate, ray_hint
from workers.perception.messages import Detection, DetectionReply, Target

NEAR_STANDOFF = 0.01  # m off the surface: well inside SR@2cm with the object in view
TOUCH_STANDOFF = -0.004  # m: slightly into the estimated surface, so the soft tip touches


def find_goal(
    query: str,
    views: list[CameraView],
    cloud: PointCloud,
    grid: OccupancyGrid,
    detector: Detector | None = None,
    candidates: int = 4,
    towards: Array | None = None,
) -> tuple[DetectionReply, list[list[Detection2D]]]:
    """The detection reply (found or not, target, candidates) and the raw per-view detections
    (with masks, for pictures)."""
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
    near = approach_candidates(
        grid, best.position, best.radius, toward, candidates, standoff=NEAR_STANDOFF
    )
    touch = approach_candidates(
        grid, best.position, best.radius, toward, candidates, standoff=TOUCH_STANDOFF
    )
    timings["candidates_s"] = time.perf_counter() - t2
    target = Target(
        label=q.label,
        position=tuple(float(x) for x in best.position),
        radius=float(best.radius),
        confidence=float(best.confidence),
        n_views=len({v for v, _ in best.support}),
        n_points=len(best.points),
        confirmed=best.confirmed,
    )
    reply = DetectionReply(
        found=True,
        query=query,
        label=q.label,
        target=target,
        candidates=near,
        touch=touch,
        detections=flat,
        hint=None if best.confirmed else target.position,
        timings=timings,
    )
    return reply, per_view
