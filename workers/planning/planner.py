"""The planning entry point: validate a request, turn goal candidates into feasible goal
configurations by IK (`workers.planning.goal_search`), search with RRT*, shortcut, densify into
waypoints for the controller."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from hyreach.actuation import validate_actuation
from hyreach.approach import CARVE_MARGIN
from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.errors import LimitError
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from workers.planning.checker import Carve, FeasibilityChecker
from workers.planning.edges import path_cost
from workers.planning.goal_search import goal_configurations
from workers.planning.problem import GoalCandidate, Plan, PlannerSettings, PlanningError
from workers.planning.rrt_star import RRTStar, SearchResult
from workers.planning.shortcut import densify, shortcut

__all__ = ["goal_configurations", "make_checker", "plan_path", "planning_bounds", "target_balls"]

WAYPOINT_STEP = 0.15  # metric units between executed waypoints
MOTION_MARGIN = 0.004  # m: clearance added to every check so edges are safe between samples


def target_balls(
    candidates: list[GoalCandidate], margin: float = CARVE_MARGIN
) -> list[tuple[Array, float, float]]:
    """(centre, radius + `margin`, radius) of the distinct goal objects the candidates name
    (m): the balls the soft segment may touch freely (`PlannerSettings.carve_margin`), the
    goal's own radius their core (`workers.planning.checker`)."""
    balls: dict[tuple[float, ...], float] = {}
    for c in candidates:
        if c.target is not None:
            key = tuple(round(x, 4) for x in c.target)
            balls[key] = max(balls.get(key, 0.0), c.target_radius)
    return [(np.asarray(k), r + margin, r) for k, r in balls.items()]


def max_reach(arm: ArmDescription) -> float:
    """Farthest the tip can be from the shoulder (m): every link and the soft segment straight."""
    dh = arm.dh
    return float(
        np.abs(dh[1:, 0]).sum() + np.abs(dh[:, 1]).sum() + arm.rigid.mount_length + arm.soft.length
    )


def check_workspace(
    grid: OccupancyGrid, arm: ArmDescription, candidates: list[GoalCandidate]
) -> None:
    """Refuse goal candidates outside the grid or beyond the arm's reach, naming them."""
    shoulder = np.array([0.0, 0.0, arm.dh[0, 0]])
    reach = max_reach(arm)
    for i, c in enumerate(candidates):
        p = np.asarray(c.position)
        if np.any(p < grid.origin) or np.any(p >= grid.upper):
            raise LimitError(
                f"goal candidate {i} at {p.round(3).tolist()} m is outside the planning "
                f"grid {grid.origin.round(3).tolist()}..{grid.upper.round(3).tolist()}"
            )
        if np.linalg.norm(p - shoulder) > reach:
            raise LimitError(
                f"goal candidate {i} at {p.round(3).tolist()} m is beyond the arm's reach "
                f"({reach:.2f} m from the shoulder)"
            )


def make_checker(
    grid: OccupancyGrid,
    arm: ArmDescription,
    settings: PlannerSettings,
    carve: Sequence[Carve] | None = None,
) -> FeasibilityChecker:
    """The checker a method plans with: ours (whole backbone, soft <= tau), no-shape (end
    effector only) or rigid-only (every link strict)."""
    if settings.method == "no-shape":
        return FeasibilityChecker(
            grid,
            arm,
            tau=0,
            mode="tip",
            carve=carve,
            motion_margin=MOTION_MARGIN,
            soft_unknown=settings.soft_unknown,
        )
    if settings.method == "rigid-only":
        return FeasibilityChecker(
            grid, arm, tau=0, rigid_only=True, carve=carve, motion_margin=MOTION_MARGIN
        )
    if settings.tau > arm.backbone.n_soft:
        raise LimitError(f"tau must be in 0..{arm.backbone.n_soft}, got {settings.tau}")
    return FeasibilityChecker(
        grid,
        arm,
        tau=settings.tau,
        mode=settings.soft_contact,
        carve=carve,
        motion_margin=MOTION_MARGIN,
        soft_unknown=settings.soft_unknown,
    )


def planning_bounds(
    arm: ArmDescription, start: Array, settings: PlannerSettings
) -> tuple[Array, Array]:
    """Joint bounds: the start +- the joint margins, within the arm's limits; pressures over
    their range (zero for the Rigid Only arm)."""
    lower, upper = arm.actuation_lower.copy(), arm.actuation_upper.copy()
    margin = np.asarray(settings.joint_margin)
    lower[:N_JOINTS] = np.maximum(lower[:N_JOINTS], start[:N_JOINTS] - margin)
    upper[:N_JOINTS] = np.minimum(upper[:N_JOINTS], start[:N_JOINTS] + margin)
    if settings.method == "rigid-only":
        upper[N_JOINTS:] = 0.0
    return lower, upper


def metric_weights(arm: ArmDescription, settings: PlannerSettings) -> Array:
    """(9,) weights: 1 per radian, `pressure_weight` per kPa."""
    return np.r_[np.ones(N_JOINTS), np.full(3, settings.pressure_weight)]


def _search(
    checker: FeasibilityChecker,
    s: PlannerSettings,
    lower: Array,
    upper: Array,
    w: Array,
    start: Array,
    goals: Array,
    deadline: float,
) -> tuple[SearchResult, FeasibilityChecker]:
    """RRT* to the goal configurations (G, 9), first (with half the time and iterations) to
    those whose soft segment touches nothing, on a way where it touches nothing either: a
    touch the planner allows (tau) still deflects the real segment, so its tip ends off the
    plan (among the simulated scenes' rigid leaves and boards it is pushed aside, not the
    leaf). On failure, or when every goal touches, the search runs again to all of them with
    tau. Returns the result and the checker it holds for (the shortcut keeps to it)."""
    clear = checker.counts(goals)[1] == 0
    if clear.any() and checker.tau > 0:
        strict = checker.with_tau(0)
        half = time.perf_counter() + (deadline - time.perf_counter()) / 2
        s_half = s.model_copy(update={"max_iterations": max(1, s.max_iterations // 2)})
        first = RRTStar(strict, s_half, lower, upper, w).search(start, goals[clear], half)
        if first.path is not None:
            goal = int(np.flatnonzero(clear)[first.goal_index])
            return replace(first, goal_index=goal), strict
    return RRTStar(checker, s, lower, upper, w).search(start, goals, deadline), checker


def plan_path(
    grid: OccupancyGrid,
    arm: ArmDescription,
    start: Array,
    candidates: list[GoalCandidate],
    settings: PlannerSettings | None = None,
) -> Plan:
    """Plan from actuation `start` (9,) to any of `candidates` in `grid`; raises
    `PlanningError` with a reason code when no plan is found within the budget."""
    s = settings or PlannerSettings()
    t0 = time.perf_counter()
    start = validate_actuation(start)
    if np.any(start < arm.actuation_lower - 1e-9) or np.any(start > arm.actuation_upper + 1e-9):
        raise LimitError("start actuation is outside the arm's limits")
    if not candidates:
        raise LimitError("at least one goal candidate is needed")
    check_workspace(grid, arm, candidates)
    checker = make_checker(grid, arm, s, target_balls(candidates, s.carve_margin))
    t_setup = time.perf_counter()
    deadline = t_setup + s.time_budget  # the budget covers IK and search; setup is per grid
    lower, upper = planning_bounds(arm, start, s)
    w = metric_weights(arm, s)
    rng = np.random.default_rng(s.seed)
    start_check = checker.check(start)
    if not start_check.feasible[0]:
        raise PlanningError(
            "start_infeasible",
            f"the start configuration is in collision (rigid "
            f"{start_check.rigid_hits[0]}, soft {start_check.soft_hits[0]} of tau {s.tau}"
            f"{', the arm collides with itself' if start_check.self_collides[0] else ''})",
        )
    goals, owner = goal_configurations(checker, arm, start, candidates, lower, upper, s, rng)
    t_ik = time.perf_counter()
    result, held = _search(checker, s, lower, upper, w, start, goals, deadline)
    t_search = time.perf_counter()
    if result.path is None:
        raise PlanningError(
            "budget_exhausted",
            f"no path found in {s.time_budget:.1f} s / "
            f"{result.iterations} iterations ({result.nodes} nodes)",
        )
    raw_cost = path_cost(result.path, w)
    short = shortcut(result.path, held, w, s.edge_resolution, s.shortcut_rounds, rng)
    t_short = time.perf_counter()
    waypoints = densify(short, w, WAYPOINT_STEP)
    # between an edge's checked configurations the certificate guarantees the needs without
    # the margin: those are what the waypoints are checked (and their contacts counted) against
    check = checker.check(waypoints, margin=False)
    if not check.feasible.all():  # cannot happen for checked edges; never hand out a bad path
        raise PlanningError("internal", "a densified waypoint failed the feasibility check")
    return Plan(
        waypoints=waypoints,
        tip_poses=tip_pose(waypoints, arm),
        rigid_hits=check.rigid_hits,
        soft_hits=check.soft_hits,
        cost=path_cost(short, w),
        raw_cost=raw_cost,
        goal_index=int(owner[result.goal_index]),
        iterations=result.iterations,
        timings={
            "setup": t_setup - t0,
            "ik": t_ik - t_setup,
            "search": t_search - t_ik,
            "shortcut": t_short - t_search,
            "total": time.perf_counter() - t0,
        },
    )
