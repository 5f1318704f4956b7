"""The occupancy grid's build time, stage by stage, on the views a reach takes first (the
16 initial viewpoints, stereo reconstruction, as the perception worker runs it), with the arm's
body carved by the compiled kernel (`grid_builder.mark_body`) and by whole-array indexing
(`mark_body_whole_array`, its first form), in the same run.

    python -m bench.grid_bench [--quick] [--no-write]

Scenes clutter and holes at seed 0 (the exploration and reconstruction are not timed). Each
stage is timed `REPS` times; medians. The two body carvings are checked to give the same grid.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from bench.report import machine_line, section_main
from hyreach import DEFAULT_ARM
from hyreach.backbone import backbone_points
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from hyreach.se3 import Array
from sim_backend.pybullet.backend import PyBulletArm
from workers.perception.exploration import ExplorationSettings, initial_viewpoints
from workers.perception.grid_builder import (
    GridSettings,
    build_grid,
    carve_free,
    fill_holes,
    free_unseen,
    mark_body,
    swept,
    zbuffer,
)
from workers.perception.pipeline import capture_at
from workers.perception.reconstructor import StereoReconstructor
from workers.perception.safe_moves import SafeMoves

SCENES = ("clutter", "holes")
REPS = 5


def mark_body_whole_array(grid: OccupancyGrid, visited: Array, margin: float) -> None:
    """`mark_body` by whole-array indexing: every ball offset of every backbone point at once,
    (points x offsets, 3) indices (the first form; the reference the kernel is held to)."""
    bb = backbone_points(np.asarray(visited, float), DEFAULT_ARM)
    v, shape = grid.voxel, np.array(grid.states.shape)
    for r in np.unique(bb.radii):
        pts = bb.points[:, bb.radii == r].reshape(-1, 3)
        k = int(np.ceil((r + margin) / v))
        off = np.stack(np.meshgrid(*[np.arange(-k, k + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
        off = off[np.linalg.norm(off * v, axis=1) <= r + margin]
        idx = (np.floor((pts - grid.origin) / v).astype(np.int64)[:, None, :] + off).reshape(-1, 3)
        idx = idx[np.all((idx >= 0) & (idx < shape), axis=1)]
        idx = idx[grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] != OCCUPIED]
        grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] = FREE


def _median_s(fn: Callable[[], object], reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _measure(scene: str, reps: int) -> tuple[object, ...]:
    """One scene's row: sizes, then the stage medians (s), then whether the carvings agree."""
    s = GridSettings()
    with PyBulletArm() as arm:
        arm.reset(scene, seed=0)
        js = arm.joint_state()
        home = np.r_[js.positions, js.pressures]
        mount_z = ExplorationSettings().mount_z
        views, applied = capture_at(
            arm, initial_viewpoints(home, arm.arm, None), SafeMoves(None, arm.arm, mount_z)
        )
    cloud = StereoReconstructor().reconstruct(views)
    visited = np.asarray(applied, float)
    body = swept(visited, s.body_steps)
    build_grid(cloud, views, s, visited, DEFAULT_ARM)  # compiled once
    base = OccupancyGrid.empty(np.array(s.lower), np.array(s.upper), s.voxel, UNKNOWN)

    def fresh() -> OccupancyGrid:
        return OccupancyGrid(base.states.copy(), base.origin, base.voxel)

    def carve() -> None:
        grid = fresh()
        for view in views:
            depth = fill_holes(zbuffer(view, cloud, s.cell))
            carve_free(grid, view, depth, s.cell, s.surface_margin)

    a, b = fresh(), fresh()
    mark_body(a, body, DEFAULT_ARM, s.body_margin)
    mark_body_whole_array(b, body, s.body_margin)
    return (
        scene,
        len(views),
        len(cloud),
        len(body),
        _median_s(lambda: build_grid(cloud, views, s, visited, DEFAULT_ARM), reps),
        _median_s(carve, reps),
        _median_s(lambda: mark_body(fresh(), body, DEFAULT_ARM, s.body_margin), reps),
        _median_s(lambda: mark_body_whole_array(fresh(), body, s.body_margin), reps),
        _median_s(lambda: free_unseen(fresh(), views, s.max_depth, s.ahead_margin_deg), reps),
        bool(np.array_equal(a.states, b.states)),
    )


def run(quick: bool) -> str:
    reps = 2 if quick else REPS
    rows = [_measure(scene, reps) for scene in (SCENES[:1] if quick else SCENES)]
    lines = [
        "## Occupancy grid build",
        "",
        machine_line(),
        "",
        f"`python -m bench.grid_bench`: the grid of the 16 initial views (stereo), medians of "
        f"{reps} runs, s. Body: the arm's body carved free at the visited configurations and "
        "the swept ones between them (`mark_body`), compiled kernel against whole-array "
        "indexing; same grid: the two carvings agree voxel for voxel.",
        "",
        "| scene | views | points | body configurations | build_grid | rays carved | body, kernel "
        "| body, whole-array | kernel speed-up | unseen space | same grid |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for sc, nv, npts, nb, total, rays, kern, whole, unseen, same in rows:
        assert isinstance(kern, float) and isinstance(whole, float)
        lines.append(
            f"| {sc} | {nv} | {npts} | {nb} | {total:.2f} | {rays:.2f} | {kern:.3f} | "
            f"{whole:.2f} | {whole / kern:.0f}x | {unseen:.2f} | {'yes' if same else 'NO'} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    section_main("grid", __doc__, run)
