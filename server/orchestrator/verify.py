"""The final check behind DONE: is the goal within 2 cm of the tip and in the tip camera's view,
judged only from what the robot senses (its tip pose sensor, the tip camera, the perception
worker's detector), never from the simulator's truth.

After the path, the tip camera photographs the end pose (view F). Within about 1 cm of a
surface the camera's near plane clips the object away, so the arm then backs off along the tip's
axis by `BACKOFF_M` (the rigid joints translate the flange; the pressures stay, so the soft
segment keeps its shape), photographs again (view B) and returns to the end pose. The perception
worker's `sight` verb finds the goal in both views and locates it from each by the size of its
silhouette (`workers.perception.sighting`). From the located centre c (B's, else F's) and the
perceived radius R:

- gap: the sensed end tip to the goal's surface, |p_tip - c| - R (an upright goal, a mug or a
  box: to its perceived upright cylinder; an elongated one: to the nearest of its reconstructed
  surface points), must be <= 1.5 cm (2 cm less the estimate's error, `ESTIMATE_MARGIN_M`);
- seen: the goal is detected in F itself (at least `MIN_SEEN_PX`), or the goal sphere reaches
  into F's field of view (`in_view`; within about 1 cm of the surface F cannot show it).

The verdict's `reason` says why DONE was refused; its `evidence` goes into a `final_check`
event.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hyreach.arm_description import DEFAULT_ARM, N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.errors import HyReachError
from hyreach.occupancy import OccupancyGrid
from hyreach.rigid_fk import rigid_fk
from hyreach.se3 import Array
from hyreach.state import CameraView
from server.orchestrator.context import PERCEPTION, ArmLink, JobContext
from server.orchestrator.pictures import png
from workers.perception.detection.query import parse_query
from workers.perception.exploration import camera_of, look_ik
from workers.perception.messages import Target
from workers.perception.sight_messages import ViewSighting, decode_sighting, encode_sight_request
from workers.planning.checker import FeasibilityChecker
from workers.planning.planner import make_checker
from workers.planning.problem import PlannerSettings

log = logging.getLogger(__name__)

SUCCESS_TOLERANCE_M = 0.02  # m: SR@2cm's distance, the sensed tip to the goal's surface
# m the estimate may be off by (dev reaches: 2.06 and 2.38 cm true read under 2 cm): DONE is
# claimed only within the tolerance less this, so a claimed DONE is one the truth confirms
ESTIMATE_MARGIN_M = 0.005
DONE_TOLERANCE_M = SUCCESS_TOLERANCE_M - ESTIMATE_MARGIN_M
BACKOFF_M = 0.05  # m back along the tip axis for view B: the camera clear of the near plane
BACKOFFS_M = (BACKOFF_M, 0.035, 0.025)  # tried in turn until the move is clear in the grid
MAX_BACKOFF_JOINT_RAD = 0.5  # rad: a back-off needing more is near a singularity; skipped
BEARING_SLACK_M = 0.015  # m beyond the radius: a non-round goal's sighting ray to its centre
LOOK_MIN_DEG = 8.0  # view B is turned towards the goal when it looks farther from it than this
# rad of joint motion per rad of look a turn towards the goal may take (at least
# MAX_BACKOFF_JOINT_RAD): the camera turns about its own centre, 25 cm ahead of the wrist, so
# the arm swings by more than the look (from home 2.2 x for a turn sideways, 2.6 x upwards;
# the final checks of the built-in scenes' development split 1.0-1.75 x); more is a wrist flip
TURN_PER_LOOK = 2.7
MIN_SEEN_PX = 50  # goal pixels for "detected in F" (the truth's visibility threshold)


@dataclass(frozen=True)
class Verdict:
    """Whether the reach may end DONE, why not (`reason`, "" when it may), and the evidence."""

    reached: bool
    reason: str
    evidence: dict[str, Any] = field(default_factory=dict)


def backoff_actuation(
    u: Array, T_world_tip: Array, distance: float, arm: ArmDescription
) -> Array | None:
    """Actuations (9,) that move the flange `distance` m back along the tip's z axis (from
    T_world_tip (4, 4), sensed) with its orientation kept and the pressures unchanged: damped
    least squares on the rigid DH model (finite-difference Jacobian, steps of at most 0.1 rad).
    None when it does not get within 1 mm and 0.5 degrees (near a singularity) or would turn a
    joint by more than `MAX_BACKOFF_JOINT_RAD`."""
    u = np.asarray(u, float)
    q0 = u[:N_JOINTS]
    q = q0.copy()
    T0 = rigid_fk(q[None], arm)[0, -1]
    goal = T0[:3, 3] - distance * T_world_tip[:3, 2]
    eps, damping = 1e-6, 1e-3
    for _ in range(30):
        batch = np.vstack([q, q + eps * np.eye(N_JOINTS)])
        T = rigid_fk(batch, arm)[:, -1]
        err = np.r_[goal - T[0, :3, 3], _rot_error(T0[:3, :3], T[0, :3, :3])]
        if np.linalg.norm(err[:3]) < 1e-5 and np.linalg.norm(err[3:]) < 1e-4:
            break
        J = np.zeros((6, N_JOINTS))
        for i in range(N_JOINTS):
            J[:3, i] = (T[i + 1, :3, 3] - T[0, :3, 3]) / eps
            J[3:, i] = -_rot_error(T[0, :3, :3], T[i + 1, :3, :3]) / eps
        step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), err)
        q = q + step * min(1.0, 0.1 / max(float(np.abs(step).max()), 1e-12))
    T = rigid_fk(q[None], arm)[0, -1]
    ok = (
        np.linalg.norm(goal - T[:3, 3]) < 1e-3
        and np.linalg.norm(_rot_error(T0[:3, :3], T[:3, :3])) < np.radians(0.5)
        and float(np.abs(q - q0).max()) <= MAX_BACKOFF_JOINT_RAD
    )
    return np.r_[q, u[N_JOINTS:]] if ok else None


def _rot_error(R_goal: Array, R: Array) -> Array:
    """Rotation vector (3,) rad, world frame, taking R to R_goal (small-angle)."""
    E = R_goal @ R.T
    return 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])


def round_goal(goal: str) -> bool:
    """Whether the goal text names a round object (or one of any shape), ranged by its sphere;
    boxes, cylinders and elongated goals are ranged to their surface points."""
    return parse_query(goal).spec.shape in ("round", "any")


def cylinder_gap(p: Array, centre: Array, radius: float, half_height: float) -> float:
    """Distance (m, >= 0; 0 inside) from the point `p` (3,) m to the solid upright cylinder
    about a vertical axis through `centre` (3,) m, of `radius` and `half_height` m."""
    d = np.asarray(p, float) - np.asarray(centre, float)
    out_xy = max(float(np.hypot(d[0], d[1])) - radius, 0.0)
    out_z = max(abs(float(d[2])) - half_height, 0.0)
    return float(np.hypot(out_xy, out_z))


def perceived_gap(p_tip: Array, target: Target, goal: str) -> float:
    """The sensed tip `p_tip` (3,) m to the perceived goal's surface (m, >= 0): the sphere of
    a round goal, the upright cylinder of an upright one (`Target.half_height`), the nearest
    of the `target`'s surface points for any other shape (the sphere when it has none)."""
    p = np.asarray(p_tip, float)
    if not round_goal(goal) and target.half_height is not None:
        return cylinder_gap(p, np.asarray(target.position), target.radius, target.half_height)
    if not round_goal(goal) and target.surface:
        pts = np.asarray(target.surface, float)
        return float(np.min(np.linalg.norm(pts - p, axis=1)))
    return max(0.0, float(np.linalg.norm(p - np.asarray(target.position))) - target.radius)


def in_view(view: CameraView, centre: Array, radius: float) -> tuple[bool, float]:
    """Whether a goal sphere (`centre` (3,) world m, `radius` m) reaches into `view`'s image,
    and the angle (deg) between the optical axis and the ray to its centre: that angle must be
    under the image's smaller half field of view plus the sphere's own angular radius
    (asin(radius / distance)). A camera inside the sphere is in it."""
    T = view.T_world_cam
    p_cam = T[:3, :3].T @ (np.asarray(centre, float) - T[:3, 3])
    distance = float(np.linalg.norm(p_cam))
    angle = float(np.degrees(np.arccos(np.clip(p_cam[2] / max(distance, 1e-9), -1.0, 1.0))))
    if distance <= radius:
        return True, angle
    H, W = view.rgb.shape[:2]
    half_fov = np.degrees(np.arctan(0.5 * min(H, W) / float(view.K[0, 0])))
    return bool(angle <= half_fov + np.degrees(np.arcsin(radius / distance))), angle


def assess(
    p_tip: Array,
    final: CameraView,
    radius: float,
    sightings: list[ViewSighting | None],
    tolerance: float = DONE_TOLERANCE_M,
    perceived: Array | None = None,
    round_goal: bool = True,
    cameras: list[Array] | None = None,
    surface: Array | None = None,
    half_height: float | None = None,
) -> Verdict:
    """The verdict from the sensed end tip position `p_tip` (3,) m, the end view `final`, the
    perceived goal `radius` m and the sightings of [F, B] (B may be absent or None).

    A round goal is located by its silhouette's size (`sighting`). Any other shape (a mug, a
    cube, a banana: the perceived radius is its enclosing sphere's, so the size says little
    of its range) is held to its bearing instead: the sighting's ray must pass within the
    goal's radius plus `BEARING_SLACK_M` of the `perceived` centre (3,) m, which is then the
    centre the gap is measured from (perception's multi-view location, confirmed in view); the
    ray starts at the sighting view's camera (`cameras`: the camera centres (3,) m of [F, B]).
    Its gap is then the tip's distance to the goal's upright cylinder when perception located
    it upright (`half_height` m, with `radius` its horizontal radius: a mug, a box; its
    surface points cover only the sides the exploration saw, and the tip often meets another),
    else to the nearest of its reconstructed `surface` points (M, 3) m, which say where a
    banana's side is (the enclosing sphere does not); without them, to that sphere."""
    s_f = sightings[0] if sightings else None
    s_b = sightings[1] if len(sightings) > 1 else None
    source, centre = "none", None
    bearing: float | None = None
    if s_b is not None and s_b.centre_m is not None:
        source, centre = "backed_off", np.asarray(s_b.centre_m, float)
    elif s_f is not None and s_f.centre_m is not None and not s_f.clipped:
        source, centre = "final", np.asarray(s_f.centre_m, float)
    if centre is not None and not round_goal and perceived is not None and cameras:
        seen_from = np.asarray(cameras[1 if source == "backed_off" else 0], float)
        ray = (centre - seen_from) / max(float(np.linalg.norm(centre - seen_from)), 1e-9)
        off = np.asarray(perceived, float) - seen_from
        bearing = float(np.linalg.norm(off - (off @ ray) * ray))
        # seen, but not where perception located it: no centre to measure to
        off_line = bearing > radius + BEARING_SLACK_M
        centre = None if off_line else np.asarray(perceived, float)
    evidence: dict[str, Any] = {
        "final_view": None if s_f is None else s_f.model_dump(),
        "backed_off_view": None if s_b is None else s_b.model_dump(),
        "located_from": source,
        "radius_m": radius,
        "round_goal": round_goal,
        "bearing_miss_m": bearing,
    }
    if centre is None:
        why = "goal not seen in the final tip views"
        if bearing is not None:
            why = f"goal seen {100 * bearing:.1f} cm off the located goal's line in the tip view"
        return Verdict(False, why, evidence)
    gap = float(np.linalg.norm(np.asarray(p_tip, float) - centre)) - radius
    gap_to = "sphere"
    if not round_goal and half_height is not None:
        gap = cylinder_gap(p_tip, centre, radius, half_height)
        gap_to = "upright cylinder"
    elif not round_goal and surface is not None and len(surface):
        pts = np.asarray(surface, float).reshape(-1, 3)
        gap = float(np.min(np.linalg.norm(pts - np.asarray(p_tip, float), axis=1)))
        gap_to = "surface points"
    cam_gap = float(np.linalg.norm(final.T_world_cam[:3, 3] - centre)) - radius
    ahead, angle = in_view(final, centre, radius)
    seen_f = s_f is not None and s_f.area_px >= MIN_SEEN_PX
    # detected in F, the camera is past the near plane and sees it; else it must face it
    visible = ahead or seen_f
    evidence.update(
        centre_m=centre,
        surface_gap_m=gap,
        gap_to=gap_to,
        camera_gap_m=cam_gap,
        off_axis_deg=angle,
        ahead=ahead,
        seen_in_final=seen_f,
        visible=visible,
    )
    if gap > tolerance:
        why = f"goal seen {100 * gap:.1f} cm from the tip (more than {100 * tolerance:.1f} cm)"
        return Verdict(False, f"{why} in the final tip view", evidence)
    if not visible:
        return Verdict(False, "goal not in view of the tip camera at the end pose", evidence)
    return Verdict(True, "", evidence)


async def final_check(
    ctx: JobContext,
    arm: ArmLink,
    target: Target,
    p_tip: Array,
    stopped: bool,
    tip_error: float | None = None,
    grid: OccupancyGrid | None = None,
    retreat: Array | None = None,
) -> Verdict:
    """DONE or not for the reach that ended with the sensed tip at `p_tip` (3,) m, for the
    perceived `target`: view F, view B (backed off and back, when the planner's checker
    finds that move clear in perception's `grid`; else back along the plan's last
    configurations `retreat` (R, 9), last first), the sighting, the verdict. A
    refusal's reason also names `tip_error` (m, the sensed tip to the plan's end) when that is
    over the tolerance. Emits `final_check` and stores the views as artifacts `final_tip.png`,
    `final_back.png`. A failure of these steps refuses DONE with its reason; it never raises a
    HyReachError."""
    if stopped:
        return Verdict(False, "stopped")
    with ctx.timed("verifying"):
        try:
            verdict = await _check(ctx, arm, target, p_tip, grid, retreat)
        except (HyReachError, TimeoutError) as exc:
            log.warning("job %s: final check failed", ctx.job_id, exc_info=True)
            verdict = Verdict(False, f"final check failed: {exc}")
    if not verdict.reached and tip_error is not None and tip_error > SUCCESS_TOLERANCE_M:
        reason = f"{verdict.reason}; tip ended {100 * tip_error:.1f} cm from the plan's end"
        verdict = Verdict(False, reason, verdict.evidence)
    ctx.emit(
        "final_check",
        reached=verdict.reached,
        reason=verdict.reason,
        tip_error_m=tip_error,
        **verdict.evidence,
    )
    return verdict


def job_checker(ctx: JobContext, grid: OccupancyGrid, target: Target) -> FeasibilityChecker:
    """The planner's checker for this job in `grid`: its method and tau (the rigid links clear,
    the soft segment within tau), the goal object carved as the planner carves it (the tip
    ends on it)."""
    opts = ctx.request.options
    key = ("job_checker", id(grid), tuple(target.position), target.radius)
    got = ctx.memo.get(key)
    if got is not None and got[0] is grid:  # built once per grid and target: its clearance
        return got[1]  # field takes a second to compute, and each back-off check asks again
    settings = PlannerSettings(method=opts.method, tau=opts.tau)
    carve = [
        (np.asarray(target.position, float), target.radius + settings.carve_margin, target.radius)
    ]
    checker = make_checker(grid, DEFAULT_ARM, settings, carve)
    ctx.memo[key] = (grid, checker)  # (the grid held, so its id is not reused)
    return checker


def _clear_move(
    ctx: JobContext,
    grid: OccupancyGrid,
    target: Target,
    u_from: Array,
    u_to: Array,
    shift: Array | None = None,
) -> bool:
    """Whether the straight move u_from -> u_to (9,) keeps the planner's needs in `grid`
    (`job_checker`), certified along the edge by the planner's own checker; with `shift` (3,)
    m, the sensed tip less the model's at `u_from`, the soft segment judged displaced by it
    (`FeasibilityChecker.check_displaced`, as the closed loop's grid guard judges it) at 17
    configurations along the move, against the needs a certified edge keeps all along it (the
    motion margin left out: the closed loop's last corrections may leave the end pose inside
    the margin, as close as the planner's own edges come, and a back-off from there is refused
    otherwise)."""
    checker = job_checker(ctx, grid, target)
    if shift is None:
        ok, _ = checker.edges(u_from[None], u_to[None], np.array([16]))
        return bool(ok[0])
    t = np.linspace(0.0, 1.0, 17)[:, None]
    path = u_from + t * (u_to - u_from)
    return bool(checker.check_displaced(path, shift, margin=False).feasible.all())


def _straight_back(
    ctx: JobContext,
    grid: OccupancyGrid | None,
    target: Target,
    u_from: Array,
    T_world_tip: Array,
    tried: list[str],
    shift: Array | None = None,
) -> tuple[Array, float] | None:
    """The farthest straight back-off (`BACKOFFS_M`) from `u_from` (9,) along the tip axis of
    `T_world_tip` (4, 4) that is clear in `grid` (with the soft segment displaced by `shift`,
    see `_clear_move`), with its distance (m); None, with the reasons appended to `tried`,
    when none is."""
    for distance in BACKOFFS_M:
        u = backoff_actuation(u_from, T_world_tip, distance, DEFAULT_ARM)
        if u is None:
            tried.append(f"{100 * distance:g} cm: no joint solution")
        elif grid is not None and not _clear_move(ctx, grid, target, u_from, u, shift):
            tried.append(f"{100 * distance:g} cm: not clear in the grid")
        else:
            return u, distance
    return None


def _back_route(
    ctx: JobContext,
    grid: OccupancyGrid | None,
    target: Target,
    u_end: Array,
    T_world_tip: Array,
    retreat: Array | None,
) -> tuple[list[Array], str]:
    """The configurations (each (9,)) to move through to view B, every move clear in `grid`
    (`_clear_move`), and how they were chosen (for the evidence): the farthest straight
    back-off along the tip axis (`BACKOFFS_M`) that is; else back along the plan (`retreat`
    (R, 9): its last configurations, last first: the planner certified the edges between
    them, and the arm came from the first) until a straight back-off from one of them is clear
    or the camera is `BACKOFF_M` off the goal's surface (`retreat_route`); then, when clear,
    the camera turned towards the goal (`_look_at_goal`); [] when there is neither (view F
    alone decides). The moves from the end pose judge the soft segment where the sensed tip
    `T_world_tip` (4, 4) puts it (`_clear_move`'s shift); those along the plan, the model's."""
    tried: list[str] = []
    shift = T_world_tip[:3, 3] - tip_pose(u_end[None], DEFAULT_ARM)[0, :3, 3]
    straight = _straight_back(ctx, grid, target, u_end, T_world_tip, tried, shift)
    route: list[Array] = []
    how = "none"
    sensed = False  # whether the route starts with the straight back-off from the end pose
    if straight is not None:
        route, how = [straight[0]], f"straight back {100 * straight[1]:g} cm"
        sensed = True
    elif retreat is not None and len(retreat) >= 2:
        # the first leg retraces the closed loop's last corrections and the guarded approach
        # (the arm just came that way, within a few mm and a few tenths of a radian); the rest
        # are the plan's own certified edges. A straight back-off from the plan's end keeps
        # the camera on the goal (the end faces it); the earlier ones look along the path.
        along = retreat_route(retreat, np.asarray(target.position, float), target.radius)
        how = f"back along the plan, {len(along)} configurations"
        for k, u in enumerate(along):
            route.append(u)
            if k == len(along) - 1:
                break
            straight = _straight_back(
                ctx, grid, target, u, tip_pose(u[None], DEFAULT_ARM)[0], tried
            )
            if straight is not None:
                route.append(straight[0])
                how = f"back along the plan, {k + 1} configurations, then straight back "
                how += f"{100 * straight[1]:g} cm"
                break
    if tried:
        how += " (straight back-offs refused: " + "; ".join(tried) + ")"
    if not route:
        return [], how
    # backed straight off with the pressures kept, the segment sags as it did at the end
    look, looked = _look_at_goal(ctx, grid, target, route[-1], shift if sensed else None)
    if look is not None:
        route.append(look)
    return route, f"{how}; {looked}"


def retreat_route(retreat: Array, centre: Array, radius: float) -> list[Array]:
    """The leading configurations of `retreat` (R, 9) to back through for view B: up to the
    first (from the second on) whose model camera is `BACKOFF_M` or more off the goal sphere
    (`centre` (3,) m, `radius` m), all of them when none is. Farther back, the path's own
    turns and the clutter it wound through hide the goal from the camera."""
    route: list[Array] = []
    for u in retreat:
        route.append(np.asarray(u, float))
        cam = camera_of(route[-1], DEFAULT_ARM)[0, :3, 3]
        if len(route) >= 2 and float(np.linalg.norm(cam - centre)) - radius >= BACKOFF_M:
            break
    return route


def turn_allowed(angle_deg: float, turn_rad: float) -> bool:
    """Whether a turn of the camera by `angle_deg` that moves some joint by `turn_rad` may be
    made: at most `TURN_PER_LOOK` times the look's angle, and never refused under
    `MAX_BACKOFF_JOINT_RAD`."""
    return turn_rad <= max(MAX_BACKOFF_JOINT_RAD, TURN_PER_LOOK * np.radians(angle_deg))


def _look_at_goal(
    ctx: JobContext,
    grid: OccupancyGrid | None,
    target: Target,
    u: Array,
    shift: Array | None = None,
) -> tuple[Array | None, str]:
    """Actuations (9,) that turn the camera at `u` (9,) towards the perceived goal, keeping its
    position (the joints only), when it looks more than `LOOK_MIN_DEG` away from it, the turn's
    joint motion suits its angle (`turn_allowed`) and the move is clear in `grid` (the soft
    segment displaced by `shift`, see `_clear_move`; not checked without a grid); else None
    (a path's earlier configurations look along the path). With what was done or why not (for
    the evidence)."""
    T = camera_of(u, DEFAULT_ARM)[0]
    to_goal = np.asarray(target.position, float) - T[:3, 3]
    angle = np.degrees(np.arccos(np.clip(T[:3, 2] @ to_goal / np.linalg.norm(to_goal), -1, 1)))
    if angle < LOOK_MIN_DEG:
        return None, f"facing the goal ({angle:.0f} deg off)"
    turned, residual = look_ik(u, T[:3, 3], np.asarray(target.position, float), DEFAULT_ARM)
    turn = float(np.abs(turned - u)[:N_JOINTS].max())
    if residual > 0.01 or not turn_allowed(angle, turn):
        return None, f"{angle:.0f} deg off, no turn (residual {residual:.3f}, {turn:.2f} rad)"
    if grid is not None and not _clear_move(ctx, grid, target, u, turned, shift):
        return None, f"{angle:.0f} deg off, the turn is not clear in the grid"
    return turned, f"turned {angle:.0f} deg to the goal"


async def _check(
    ctx: JobContext,
    arm: ArmLink,
    target: Target,
    p_tip: Array,
    grid: OccupancyGrid | None,
    retreat: Array | None,
) -> Verdict:
    js = await arm.run("joint_state")
    u_end = np.r_[js.positions, js.pressures].astype(float)
    pose = await arm.run("read_pose")
    final: CameraView = await arm.run("capture")
    views = [final]
    back_tip = None
    route, how = _back_route(ctx, grid, target, u_end, np.asarray(pose.T_world_tip), retreat)
    if route:
        try:
            for u in route:
                await arm.run("actuate", u)
            views.append(await arm.run("capture"))
            back_tip = np.asarray((await arm.run("read_pose")).position, float)
        finally:
            for u in [*route[-2::-1], u_end]:  # the same way back: the reach ends where it was
                await arm.run("actuate", u)
    for view, name in zip(views, ("final_tip.png", "final_back.png"), strict=False):
        ctx.store.put_artifact(ctx.job_id, name, "image/png", png(view.rgb))
        ctx.emit("artifact", name=name, artifact=f"/reach/{ctx.job_id}/artifacts/{name}")
    payload = encode_sight_request(
        ctx.request.goal, views, target.radius, np.asarray(target.position, float), target.bands
    )
    rep = decode_sighting(await ctx.call(PERCEPTION, "sight", payload, ctx.timeouts.detect))
    verdict = assess(
        p_tip,
        final,
        target.radius,
        rep.sightings,
        perceived=np.asarray(target.position, float),
        round_goal=round_goal(ctx.request.goal),  # not a box, cylinder or elongated
        cameras=[v.T_world_cam[:3, 3] for v in views],
        surface=np.asarray(target.surface, float).reshape(-1, 3),
        half_height=target.half_height,
    )
    verdict.evidence["back_route"] = how
    verdict.evidence["backoff_m"] = (
        None if back_tip is None else float(np.linalg.norm(back_tip - np.asarray(p_tip, float)))
    )
    return verdict


__all__ = [
    "DONE_TOLERANCE_M",
    "SUCCESS_TOLERANCE_M",
    "Verdict",
    "assess",
    "backoff_actuation",
    "final_check",
    "job_checker",
    "retreat_route",
]
