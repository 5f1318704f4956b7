"""The whole perception stage on one arm, in-process: explore, reconstruct, build the grid,
find the goal, and explore further (next-best views) while it is not found, up to a bound.
Used by `hyreach perceive` and the benchmarks; the service runs the same steps across workers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView
from sim_backend.protocol import ArmBackend
from workers.perception.cloud import PointCloud
from workers.perception.detection.detector import Detection2D, Detector
from workers.perception.detection.query import parse_query
from workers.perception.exploration import (
    ExplorationSettings,
    initial_viewpoints,
    next_best_views,
)
from workers.perception.goal import find_goal
from workers.perception.grid_builder import GridSettings, build_grid
from workers.perception.messages import DetectionReply
from workers.perception.reconstructor import Reconstructor, StereoReconstructor
from workers.perception.safe_moves import SafeMoves, transit


@dataclass
class PerceptionRun:
    """Everything one perception stage produced; `reply.found` says whether the goal was."""

    views: list[CameraView]
    visited: Array
    cloud: PointCloud
    grid: OccupancyGrid
    reply: DetectionReply
    detections: list[list[Detection2D]]
    rounds: int
    timings: dict[str, float] = field(default_factory=dict)


def capture_at(
    arm: ArmBackend, actuations: Array, safe: SafeMoves | None = None
) -> tuple[list[CameraView], list[Array]]:
    """Move through viewpoints (M, 9) and capture one view at each; the applied actuations.
    Each move goes the way exploration checked it (`transit` with `safe`, default: clear of
    the table under the arm, no obstacle known)."""
    safe = safe or SafeMoves(None, arm.arm)
    views, applied = [], []
    for u in actuations:
        move_to(arm, u, safe)
        report = arm.actuate(np.asarray(u, dtype=float))
        applied.append(report.applied)
        views.append(arm.capture())
    return views, applied


def move_to(arm: ArmBackend, u: Array, safe: SafeMoves) -> None:
    """Move the arm from where it is to just before `u` (9,) through `transit`'s steps (the
    caller commands `u` itself)."""
    js = arm.joint_state()
    for way in transit(np.r_[js.positions, js.pressures], u, safe)[:-1]:
        arm.actuate(way)


def perceive(
    arm: ArmBackend,
    query: str,
    home: Array,
    reconstructor: Reconstructor | None = None,
    detector: Detector | None = None,
    exploration: ExplorationSettings | None = None,
    grid_settings: GridSettings | None = None,
    max_rounds: int = 2,
    nbv_count: int = 6,
) -> PerceptionRun:
    """Run perception for `query` from `home` (9,) and return the arm to home afterwards. A goal
    found but not confirmed (the reply's `hint`) gets one more round of views aimed at it, even
    after `max_rounds` rounds of looking for it."""
    parse_query(query)  # a malformed goal fails before anything moves
    recon = reconstructor or StereoReconstructor()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    mount_z = (exploration or ExplorationSettings()).mount_z
    views, applied = capture_at(
        arm, initial_viewpoints(home, arm.arm, exploration), SafeMoves(None, arm.arm, mount_z)
    )
    timings["explore_s"] = time.perf_counter() - t0
    rounds = 0
    found: tuple[DetectionReply, PointCloud, OccupancyGrid, list[list[Detection2D]]] | None = None
    while True:
        t1 = time.perf_counter()
        cloud = recon.reconstruct(views)
        t2 = time.perf_counter()
        visited = np.array(applied)
        grid = build_grid(cloud, views, grid_settings, visited, arm.arm)
        t3 = time.perf_counter()
        reply, per_view = find_goal(query, views, cloud, grid, detector)
        t4 = time.perf_counter()
        timings["reconstruct_s"] = timings.get("reconstruct_s", 0.0) + t2 - t1
        timings["grid_s"] = timings.get("grid_s", 0.0) + t3 - t2
        timings["detect_s"] = timings.get("detect_s", 0.0) + t4 - t3
        if reply.found:
            if reply.hint is None or found is not None:
                break  # confirmed, or already looked again once
            found = (reply, cloud, grid, per_view)
        # a goal first found, unconfirmed, in the last round still gets its round aimed at it
        if rounds >= max_rounds + (found is not None):
            break
        rounds += 1
        t5 = time.perf_counter()
        hint = None if reply.hint is None else np.asarray(reply.hint)
        more, _ = next_best_views(
            grid, home, visited, arm.arm, nbv_count, hint, seed=rounds, start=visited[-1]
        )
        if len(more) == 0:
            break
        new_views, new_applied = capture_at(arm, more, SafeMoves(grid, arm.arm, mount_z))
        views += new_views
        applied += new_applied
        timings["explore_s"] += time.perf_counter() - t5
    if not reply.found and found is not None:
        reply, cloud, grid, per_view = found
    move_to(arm, home, SafeMoves(grid, arm.arm, mount_z))
    arm.actuate(np.asarray(home, dtype=float))
    timings["total_s"] = time.perf_counter() - t0
    return PerceptionRun(views, np.array(applied), cloud, grid, reply, per_view, rounds, timings)
