"""The perception worker: serves `viewpoints`, `reconstruct`, `detect` and `sight` on zenoh
(`hyreach/perception/<id>/<verb>`), announcing itself as `hyreach/workers/perception/<id>`.

It only ever sees RGB images and the camera poses the robot knows; it serves the stereo
reconstructor only (the depth oracle is an in-process ablation, never on the wire). Messages:
see `workers.perception.messages` and docs/ZENOH.md.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import zenoh

from hyreach.arm_description import DEFAULT_ARM, ArmDescription
from hyreach.errors import ConfigError
from workers.perception.detection.classifier import WEIGHTS
from workers.perception.detection.detector import ColourShapeDetector, Detector
from workers.perception.detection.query import parse_query
from workers.perception.exploration import initial_viewpoints, next_best_views
from workers.perception.goal import find_goal
from workers.perception.grid_builder import GridSettings, build_grid
from workers.perception.messages import (
    decode_detect_request,
    decode_reconstruct_request,
    decode_viewpoints_request,
    encode_detection,
    encode_reconstruction,
    encode_viewpoints,
)
from workers.perception.reconstructor import PairCache, StereoReconstructor
from workers.perception.sight_messages import (
    SightReply,
    ViewSighting,
    decode_sight_request,
    encode_sighting,
)
from workers.perception.sighting import close_up_detector, sight
from workers.runtime.node import WorkerNode

KIND = "perception"


class PerceptionService:
    """The perception handlers on wire frames, independent of zenoh."""

    def __init__(self, arm: ArmDescription = DEFAULT_ARM, detector: Detector | None = None) -> None:
        self.arm = arm
        self.detector = detector or ColourShapeDetector()
        self.close_up = close_up_detector()
        self.pairs = PairCache()  # a reach's later rounds match only their new pairs

    def viewpoints(self, data: bytes) -> bytes:
        t0 = time.perf_counter()
        req, grid, visited = decode_viewpoints_request(data)
        home = np.asarray(req.home)
        if grid is None:
            vps = initial_viewpoints(home, self.arm)[: req.count]
            coverage = [0.0] * len(vps)
        else:
            hint = None if req.target_hint is None else np.asarray(req.target_hint)
            # the service's arm waits at home between rounds: the views start (and end) there
            vps, coverage = next_best_views(grid, home, visited, self.arm, req.count, hint)
        return encode_viewpoints(vps, coverage, {"viewpoints_s": time.perf_counter() - t0})

    def reconstruct(self, data: bytes) -> bytes:
        req, views, visited = decode_reconstruct_request(data)
        s = req.settings
        t0 = time.perf_counter()
        recon = StereoReconstructor(cache=self.pairs)
        cloud = recon.reconstruct(views)
        t1 = time.perf_counter()
        gs = GridSettings(
            lower=s.lower, upper=s.upper, voxel=s.voxel, unseen_free=s.operator_guarantee
        )
        grid = build_grid(cloud, views, gs, visited, self.arm)
        timings = {**recon.timings, "reconstruct_s": t1 - t0, "grid_s": time.perf_counter() - t1}
        return encode_reconstruction(cloud, grid, timings)

    def detect(self, data: bytes) -> bytes:
        req, views, cloud, grid = decode_detect_request(data)
        reply, _ = find_goal(
            req.query, views, cloud, grid, self.detector, req.candidates, np.asarray(req.towards)
        )
        return encode_detection(reply)

    def sight(self, data: bytes) -> bytes:
        """The goal in the tip views at the end of a reach, located from each alone."""
        t0 = time.perf_counter()
        req, views = decode_sight_request(data)
        expected = None if req.expected is None else np.asarray(req.expected)
        found = sight(parse_query(req.query), views, req.radius, expected, self.close_up, req.bands)
        reply = SightReply(
            query=req.query,
            sightings=[None if s is None else ViewSighting.of(s) for s in found],
            timings={"sight_s": time.perf_counter() - t0},
        )
        return encode_sighting(reply)


DETECTOR_WEIGHTS_ENV = "HYREACH_DETECTOR_WEIGHTS"  # a region classifier file other than the default


def detector_weights() -> str:
    """The region classifier the worker's detectors use: `HYREACH_DETECTOR_WEIGHTS` when set
    (its file must exist, with its report beside it), else the shipped default."""
    path = os.environ.get(DETECTOR_WEIGHTS_ENV, "")
    if not path:
        return str(WEIGHTS)
    if not Path(path).is_file():
        raise ConfigError(f"{DETECTOR_WEIGHTS_ENV}={path}: no such file")
    return path


def serve(session: zenoh.Session, worker_id: str, arm: ArmDescription = DEFAULT_ARM) -> WorkerNode:
    """Start serving on `session`; returns the node (call `.close()` to stop)."""
    weights = detector_weights()
    s = PerceptionService(arm, ColourShapeDetector(weights=weights))
    s.close_up = replace(s.close_up, weights=weights)
    handlers = {
        "viewpoints": s.viewpoints,
        "reconstruct": s.reconstruct,
        "detect": s.detect,
        "sight": s.sight,
    }
    return WorkerNode(session, KIND, worker_id, handlers)
