"""One reach, start to end: the DESIGN.md state machine over the stages. Returns the
`ReachResult`; raises `ReachFailedError` (or a worker error) to end FAILED."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hyreach.errors import HyReachError
from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from server.orchestrator.context import ARM, ArmLink, JobContext, NoPlanError, ReachFailedError
from server.orchestrator.correcting import correction, correction_start, deflection_backs
from server.orchestrator.executing import execute
from server.orchestrator.pictures import path_picture
from server.orchestrator.planning import plan_reach
from server.orchestrator.scene3d import publish
from server.orchestrator.scoring import Scorer
from server.orchestrator.sensing import Scene, detect, explore, find_goal, reconstruct
from server.orchestrator.verify import Verdict, final_check, job_checker, perceived_gap
from server.schemas import ReachResult
from workers.control.motion_guard import GuardSpec
from workers.perception.messages import MAX_VIEWS, DetectionReply, Target
from workers.planning.problem import Plan, PlannerSettings

LOOK_SPOTS = 2  # places looked at per look-again round (a view and its two stereo partners each)


async def run_reach(ctx: JobContext) -> ReachResult:
    req = ctx.request
    if not ctx.fleet.is_live(ARM, req.arm_id):
        raise ReachFailedError(
            f"arm {req.arm_id!r} is not live (no token hyreach/workers/arm/{req.arm_id})"
        )
    t0 = time.perf_counter()
    arm = ArmLink(ctx)
    try:
        if req.scene is not None:
            with ctx.timed("reset"):
                pose = await arm.run("reset", req.scene, req.seed)
            ctx.emit("arm_reset", scene=req.scene, seed=req.seed, tip_position_m=pose.position)
        name = req.options.score_object
        scorer = None if name is None else Scorer(ctx, arm, name)
        if scorer is not None:
            await scorer.start()
        try:
            return await _reach(ctx, arm, scorer, t0)
        except HyReachError:
            if scorer is not None:
                await scorer.finish(failed=True)
            raise
    finally:
        arm.close()


async def plan_looking(
    ctx: JobContext, arm: ArmLink, scene: Scene, detection: DetectionReply
) -> tuple[Plan, DetectionReply, GoalCandidate]:
    """PLANNING, and when no plan is found because unknown space blocks the goal
    configurations, up to `look_rounds` times: next-best views aimed where it blocks them
    (the planner's spots, `NoPlanError.look_at`: the round's `extra_views` shared by the
    first `LOOK_SPOTS`, each view with its stereo partners), the grid rebuilt, the goal
    located again, and planning again. Returns the plan, the detection it was planned for and
    the candidate it reaches."""
    opts = ctx.request.options
    for look in range(opts.look_rounds + 1):
        assert scene.grid is not None
        try:
            plan, cand = await plan_reach(ctx, scene.grid, scene.home, detection)
            return plan, detection, cand
        except NoPlanError as exc:
            if not exc.look_at or look == opts.look_rounds or len(scene.views) >= MAX_VIEWS:
                raise
            spots = exc.look_at[: min(LOOK_SPOTS, opts.extra_views)]
            ctx.emit("look_again", round=look + 1, look_at=spots, reason=str(exc))
            round_ = opts.explore_rounds + 2 + look  # after the finding and confirming rounds
            share = np.diff(np.linspace(0, opts.extra_views, len(spots) + 1).round()).astype(int)
            for spot, count in zip(spots, share, strict=True):
                await explore(ctx, arm, scene, int(count), round_, spot)
            await reconstruct(ctx, scene)
            again = await detect(ctx, scene)
            if again.found and (again.candidates or again.touch):
                detection = again  # located again on the better grid
    raise AssertionError("unreachable")  # the loop returns or raises


SIMULATED_KINDS = ("pybullet", "rigid-only", "planar")  # arms whose workspace is known clear


def unseen_is_free(arm_kind: str, option: bool | None) -> bool:
    """Whether space no camera view covered counts as free for this reach: the request's
    `operator_guarantee` when it names one, else only on a simulated arm (a hardware arm's
    unseen space stays unknown, and the rigid links keep out of it)."""
    return arm_kind in SIMULATED_KINDS if option is None else option


def motion_guard(ctx: JobContext, grid: OccupancyGrid, target: Target) -> GuardSpec:
    """The closed loop's guard for this job: perception's grid, the job's method and tau, the
    goal carved as the planner carves it."""
    opts = ctx.request.options
    return GuardSpec(
        origin=(float(grid.origin[0]), float(grid.origin[1]), float(grid.origin[2])),
        voxel=float(grid.voxel),
        method=opts.method,
        tau=opts.tau,
        target=(float(target.position[0]), float(target.position[1]), float(target.position[2])),
        target_radius=float(target.radius),
        carve_margin=PlannerSettings().carve_margin,
    )


async def _reach(ctx: JobContext, arm: ArmLink, scorer: Scorer | None, t0: float) -> ReachResult:
    """The stages after the reset (and the first truth reading, when scoring)."""
    js = await arm.run("joint_state")
    info = await arm.run("describe")
    scene = Scene(
        home=np.r_[js.positions, js.pressures].astype(float),
        operator_guarantee=unseen_is_free(info.kind, ctx.request.options.operator_guarantee),
    )
    detection = await find_goal(ctx, arm, scene)
    plan, detection, cand = await plan_looking(ctx, arm, scene, detection)
    assert scene.grid is not None and detection.target is not None
    ended = await _follow(ctx, arm, scene, scorer, plan, cand, detection)
    check = await _check(ctx, arm, scene, scorer, detection, plan, ended)
    for round_ in range(ctx.request.options.correction_rounds):
        fix = (
            None
            if ended.stopped
            else correction(
                check, detection, ended.p_tip, ended.tip_error, scene.grid, ctx.request.goal, cand
            )
        )
        if fix is None:
            break
        js = await arm.run("joint_state")
        here = np.r_[js.positions, js.pressures].astype(float)
        assert fix.detection.target is not None
        at_least = deflection_backs(ended.errors) if fix.deflected else 0
        back = correction_start(
            job_checker(ctx, scene.grid, fix.detection.target), here, plan.waypoints, at_least
        )
        ctx.emit(
            "correcting",
            round=round_ + 1,
            why=fix.why,
            moved_m=fix.moved_m,
            backed_through=None if back is None else len(back),
        )
        if back is None:
            why = "the end pose is not clear in the grid, nor any of the plan's last ones"
            ctx.emit("correction_failed", round=round_ + 1, reason=why)
            break
        ended_at = here
        if back:  # back the way the arm came, to a start the planner accepts
            for u in back:
                await arm.run("actuate", u)
            js = await arm.run("joint_state")
            here = np.r_[js.positions, js.pressures].astype(float)
        try:
            plan, cand, again = await _plan_correction(
                ctx, scene.grid, here, fix.detection, detection, round_ + 1
            )
        except ReachFailedError as exc:  # the first verdict stands, where it was judged
            ctx.emit("correction_failed", round=round_ + 1, reason=str(exc))
            for u in [*back[-2::-1], ended_at] if back else []:
                await arm.run("actuate", u)
            break
        detection = again
        assert detection.target is not None
        ended = await _follow(ctx, arm, scene, scorer, plan, cand, detection)
        check = await _check(ctx, arm, scene, scorer, detection, plan, ended)
    spent = 0.0 if scorer is None else scorer.seconds
    ctx.timings["total"] = round(time.perf_counter() - t0 - spent, 4)
    assert detection.target is not None
    target = np.asarray(detection.target.position, float)
    # the perceived surface (a touch goal lies inside it, so the tip stops short of the pose):
    # a round goal's sphere, an upright one's cylinder, any other's nearest reconstructed point
    surface_gap = perceived_gap(ended.p_tip, detection.target, ctx.request.goal)
    return ReachResult(
        reached=check.reached,
        reason=check.reason,
        tip_error_m=ended.tip_error,
        target_distance_m=surface_gap,
        tip_position_m=tuple(ended.p_tip.round(5)),
        target_position_m=tuple(target.round(5)),
        views=len(scene.views),
        plan_cost=plan.cost,
        waypoints=ended.waypoints,
        timings_s=dict(ctx.timings),
        profile_s=ctx.time_profile(),
        **ctx.scored,
    )


@dataclass(frozen=True)
class Ended:
    """Where a followed plan ended: the sensed tip `p_tip` (3,) m, its distance to the plan's
    end (m), whether the execution was stopped, the waypoints sent."""

    p_tip: Array
    tip_error: float
    stopped: bool
    waypoints: int
    errors: list[float | None]  # (P,) m: the sensed tip to each path waypoint, as executed


async def _plan_correction(
    ctx: JobContext,
    grid: OccupancyGrid,
    here: Array,
    fix: DetectionReply,
    followed: DetectionReply,
    round_no: int,
) -> tuple[Plan, GoalCandidate, DetectionReply]:
    """Correction `round_no`'s plan from `here` (9,) to the `fix` detection, its candidate and
    the detection planned to: when `fix` holds only some of the `followed` detection's
    candidates (another side after a deflection) and none of them plans, `followed`."""
    try:
        return (*await plan_reach(ctx, grid, here, fix), fix)
    except ReachFailedError:
        narrowed = fix.target == followed.target and (
            fix.candidates != followed.candidates or fix.touch != followed.touch
        )
        if not narrowed:
            raise
        why = "no plan from another side: every side again"
        ctx.emit("correcting", round=round_no, why=why, moved_m=0.0, backed_through=0)
        return (*await plan_reach(ctx, grid, here, followed), followed)


async def _check(
    ctx: JobContext,
    arm: ArmLink,
    scene: Scene,
    scorer: Scorer | None,
    detection: DetectionReply,
    plan: Plan,
    ended: Ended,
) -> Verdict:
    """The final check of the reach that followed `plan` and `ended` there (with a `verifying`
    score mark first when scoring)."""
    assert detection.target is not None
    if scorer is not None:  # the tally so far: the check's own back-off moves told apart
        await scorer.mark("verifying")
    retreat = plan.waypoints[-1:-7:-1]  # the plan's last configurations, last first
    return await final_check(
        ctx,
        arm,
        detection.target,
        ended.p_tip,
        ended.stopped,
        ended.tip_error,
        scene.grid,
        retreat,
    )


async def _follow(
    ctx: JobContext,
    arm: ArmLink,
    scene: Scene,
    scorer: Scorer | None,
    plan: Plan,
    cand: GoalCandidate,
    detection: DetectionReply,
) -> Ended:
    """EXECUTING `plan` to `cand` of `detection` (guarded approach after a stand-off plan,
    the grid guard on every closed-loop move), the path picture, and the truth's score when
    scoring (the last one made is the reach's)."""
    assert scene.grid is not None and detection.target is not None
    path = plan.tip_poses[1:] if len(plan.tip_poses) > 1 else plan.tip_poses
    planned = plan.waypoints[1:] if len(plan.waypoints) > 1 else plan.waypoints
    if scorer is not None:
        await scorer.mark("executing")
    target = np.asarray(detection.target.position, float)
    scene.view3d.detection(detection)  # the detection followed (a correction's, say)
    scene.view3d.plan(plan.waypoints, plan.tip_poses)
    publish(ctx, scene.view3d)
    # a plan to a stand-off goal ends off the surface: the guarded approach closes the gap
    standoff = cand in detection.candidates
    run = await execute(
        ctx,
        arm,
        path,
        None if scorer is None else scorer.on_waypoint,
        planned if ctx.request.options.feedforward else None,
        ctx.request.options.guarded_approach_m if standoff else 0.0,
        guard=(motion_guard(ctx, scene.grid, detection.target), scene.grid),
    )
    pose = await arm.run("read_pose")
    p_tip = np.asarray(pose.position, float)
    tip_error = float(np.linalg.norm(p_tip - path[-1][:3, 3]))
    executed = np.array([path[i][:3, 3] for i in sorted(run.waypoints)] + [p_tip], dtype=float)
    picture = path_picture(
        scene.grid, plan.tip_poses[:, :3, 3], executed, target, detection.target.radius
    )
    ctx.store.put_artifact(ctx.job_id, "path.png", "image/png", picture)
    ctx.emit("artifact", name="path.png", artifact=f"/reach/{ctx.job_id}/artifacts/path.png")
    scene.view3d.executed(executed)
    publish(ctx, scene.view3d)
    if scorer is not None:
        await scorer.finish()
    errors = [run.waypoints.get(i, {}).get("position_error_m") for i in range(len(path))]
    return Ended(p_tip, tip_error, run.stopped, len(path), errors)


__all__ = ["ReachFailedError", "run_reach"]
