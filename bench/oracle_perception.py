"""ABLATION ONLY: an oracle perception worker that answers the perception contract from the
simulator's truth (ground-truth grid, true goal position), so the service benchmark can measure
planning, control and the gateway apart from reconstruction (`bench.service_bench
--oracle-perception`). Never a default; the product uses `hyreach worker perception`."""

from __future__ import annotations

import numpy as np
import zenoh

from hyreach.approach import approach_candidates
from hyreach.primitive_sdf import bounding_box
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.perception.cloud import PointCloud
from workers.perception.messages import (
    DetectionReply,
    Target,
    decode_detect_request,
    decode_reconstruct_request,
    decode_viewpoints_request,
    encode_detection,
    encode_reconstruction,
    encode_viewpoints,
)
from workers.runtime.node import WorkerNode


class TruthPerception:
    def __init__(self, scene: str, seed: int = 0, delay: float = 0.0) -> None:
        self.inst = instantiate(load_scene(scene), seed)
        self.grid = ground_truth_grid(self.inst)
        self.delay = delay  # s slept in reconstruct, to make a mid-call kill possible

    def viewpoints(self, data: bytes) -> bytes:
        req, _, _ = decode_viewpoints_request(data)
        home = np.asarray(req.home, float)
        acts = np.repeat(home[None], req.count, axis=0)
        acts[:, 0] += np.linspace(-0.04, 0.04, req.count)  # small pans around home
        return encode_viewpoints(acts, [0.0] * req.count, {"viewpoints": 0.0})

    def reconstruct(self, data: bytes) -> bytes:
        import time

        decode_reconstruct_request(data)
        time.sleep(self.delay)
        return encode_reconstruction(PointCloud.empty(), self.grid, {"reconstruct": self.delay})

    def detect(self, data: bytes) -> bytes:
        req, _, _, grid = decode_detect_request(data)
        names = [n for n in self.inst.goal_names if n in req.query.lower()]
        if not names:
            return encode_detection(DetectionReply(found=False, query=req.query))
        lo, hi = bounding_box(self.inst.goal(names[0]).shape)
        centre, radius = (lo + hi) / 2, float(np.max(hi - lo) / 2)
        cands = approach_candidates(grid, centre, radius, towards=np.array([0.3, 0.0, 0.5]))
        target = Target(
            label=names[0],
            position=tuple(centre),
            radius=radius,
            confidence=1.0,
            n_views=1,
            n_points=0,
        )
        return encode_detection(
            DetectionReply(
                found=True, query=req.query, label=names[0], target=target, candidates=cands[:4]
            )
        )


def serve_truth_perception(
    session: zenoh.Session, worker_id: str, scene: str, seed: int = 0, delay: float = 0.0
) -> WorkerNode:
    p = TruthPerception(scene, seed, delay)
    handlers = {"viewpoints": p.viewpoints, "reconstruct": p.reconstruct, "detect": p.detect}
    return WorkerNode(session, "perception", worker_id, handlers)
