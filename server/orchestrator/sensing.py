"""EXPLORING, RECONSTRUCTING and DETECTING: viewpoints from perception, the arm moved there
and photographed, the views reconstructed into a grid, the goal found in them; more
(next-best) views while the goal is not found, for a bounded number of rounds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hyreach.arm_description import DEFAULT_ARM
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView, JointState
from server.orchestrator.context import PERCEPTION, ArmLink, JobContext, ReachFailedError
from server.orchestrator.pictures import png
from server.orchestrator.scene3d import Scene3D, publish
from server.schemas import JobState
from workers.perception.cloud import PointCloud
from workers.perception.exploration import ExplorationSettings
from workers.perception.messages import (
    MAX_VIEWS,
    DetectionReply,
    ReconstructionSettings,
    decode_detection,
    decode_reconstruction,
    decode_viewpoints,
    encode_detect_request,
    encode_reconstruct_request,
    encode_viewpoints_request,
)
from workers.perception.safe_moves import SafeMoves, transit


@dataclass
class Scene:
    """What the robot has learned about the scene so far."""

    home: Array  # (9,) actuations the job started from (rad, kPa)
    views: list[CameraView] = field(default_factory=list)
    visited: list[Array] = field(default_factory=list)  # (9,) where each view was taken
    cloud: PointCloud | None = None
    # space no view covered counts as free (`ReconstructionSettings.operator_guarantee`)
    operator_guarantee: bool = False
    grid: OccupancyGrid | None = None
    view3d: Scene3D = field(default_factory=Scene3D)  # the operator page's 3-D view


async def explore(
    ctx: JobContext,
    arm: ArmLink,
    scene: Scene,
    count: int,
    round_: int = 0,
    hint: tuple[float, float, float] | None = None,
) -> None:
    """EXPLORING: ask perception for `count` viewpoints (next-best views once a grid exists),
    visit each, capture, and return to home. Every move goes the way perception checked it
    (`transit`: through steps along the straight joint-space line where the direct move is not
    clear of the grid and the table under the arm), never the arm's own way between far
    configurations."""
    ctx.enter(JobState.EXPLORING, round=round_)
    count = min(count, MAX_VIEWS - len(scene.views))
    if count <= 0:
        return
    with ctx.timed("viewpoints"):
        payload = encode_viewpoints_request(
            scene.home,
            count,
            grid=scene.grid,
            visited=np.array(scene.visited) if scene.visited else None,
            target_hint=None if hint is None else np.asarray(hint),
        )
        acts, rep = decode_viewpoints(
            await ctx.call(PERCEPTION, "viewpoints", payload, ctx.timeouts.viewpoints)
        )
        ctx.spend_all("worker.perception", rep.timings)
    ctx.emit("viewpoints", count=len(acts), coverage=rep.coverage, next_best=scene.grid is not None)
    with ctx.timed("exploring"):
        safe = SafeMoves(scene.grid, DEFAULT_ARM, ExplorationSettings().mount_z)
        joints: JointState = await arm.run("joint_state")
        here = np.r_[joints.positions, joints.pressures]
        for u in acts[:count]:
            for way in transit(here, u, safe)[:-1]:
                await arm.run("actuate", way)
            report = await arm.run("actuate", np.asarray(u, float))
            here = np.asarray(report.applied, float)
            view: CameraView = await arm.run("capture")
            index = len(scene.views)
            scene.views.append(view)
            scene.visited.append(np.asarray(report.applied, float))
            name = f"view_{index:02d}.png"
            ctx.store.put_artifact(ctx.job_id, name, "image/png", png(view.rgb))
            ctx.emit(
                "view",
                index=index,
                camera_position_m=view.T_world_cam[:3, 3],
                clipped=bool(np.any(report.clipped)),
                settled=report.settled,
                artifact=f"/reach/{ctx.job_id}/artifacts/{name}",
            )
        for way in transit(here, scene.home, safe):
            await arm.run("actuate", way)


async def reconstruct(ctx: JobContext, scene: Scene) -> None:
    """RECONSTRUCTING: every view so far -> point cloud and occupancy grid."""
    ctx.enter(JobState.RECONSTRUCTING, views=len(scene.views))
    with ctx.timed("reconstructing"):
        data = await ctx.call(
            PERCEPTION,
            "reconstruct",
            encode_reconstruct_request(
                scene.views,
                ReconstructionSettings(operator_guarantee=scene.operator_guarantee),
                visited=np.array(scene.visited),
            ),
            ctx.timeouts.reconstruct,
        )
        scene.cloud, scene.grid, rep = decode_reconstruction(data)
        ctx.spend_all(
            "worker.perception", rep.timings, skip=("pairs", "pairs_reused", "reconstruct_s")
        )
    ctx.emit(
        "reconstruction",
        n_points=rep.n_points,
        counts=rep.counts,
        grid_shape=list(scene.grid.states.shape),
        grid_voxel_m=rep.grid_voxel,
        timings=rep.timings,
    )
    scene.view3d.reconstruction(scene.cloud, scene.grid, scene.views)
    publish(ctx, scene.view3d)


async def detect(ctx: JobContext, scene: Scene) -> DetectionReply:
    """DETECTING: the goal text in the views, located with the cloud and grid."""
    assert scene.cloud is not None and scene.grid is not None
    ctx.enter(JobState.DETECTING)
    with ctx.timed("detecting"):
        payload = encode_detect_request(ctx.request.goal, scene.views, scene.cloud, scene.grid)
        rep = decode_detection(await ctx.call(PERCEPTION, "detect", payload, ctx.timeouts.detect))
        ctx.spend_all("worker.perception", rep.timings)
    ctx.emit(
        "detection",
        found=rep.found,
        label=rep.label,
        target=None if rep.target is None else rep.target.model_dump(exclude={"surface"}),
        surface_points=0 if rep.target is None else len(rep.target.surface),
        candidates=len(rep.candidates),
        touch=len(rep.touch),
        runner_up=None if rep.runner_up is None else rep.runner_up.model_dump(exclude={"surface"}),
        margin=rep.margin,
        ambiguous=rep.ambiguous,
        detections=[d.model_dump() for d in rep.detections[:16]],
        timings=rep.timings,
    )
    if rep.target is not None:
        scene.view3d.detection(rep)
        publish(ctx, scene.view3d)
    return rep


async def find_goal(ctx: JobContext, arm: ArmLink, scene: Scene) -> DetectionReply:
    """Explore, reconstruct and detect until the goal is found, with at most
    `explore_rounds` extra rounds of next-best views; then FAILED "goal not found". A goal
    found but not confirmed (perception's `hint`) gets one round of views aimed at it, even
    after the last of those rounds."""
    opts = ctx.request.options
    await explore(ctx, arm, scene, opts.views)
    found: DetectionReply | None = None
    round_ = 0
    while True:
        await reconstruct(ctx, scene)
        rep = await detect(ctx, scene)
        if rep.found and (rep.candidates or rep.touch):
            if rep.hint is None or found is not None:
                return rep  # confirmed, or already looked again once
            found = rep
        # a goal first found, unconfirmed, in the last round still gets its round aimed at it
        last = opts.explore_rounds + (found is not None)
        if round_ >= last or len(scene.views) >= MAX_VIEWS:
            break
        round_ += 1
        await explore(ctx, arm, scene, opts.extra_views, round_, rep.hint)
    if found is not None:
        return found
    raise ReachFailedError(
        f"goal not found: {ctx.request.goal!r} was not seen in {len(scene.views)} views"
    )
