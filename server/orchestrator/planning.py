"""PLANNING: the detection's candidates (touch first, then stand-off, or the other way round
by the job's `approach` option) sent to a planning worker with the job's method, tau and
budget; on failure the other candidate set, then replans with a new seed and a larger budget,
a bounded number of times.

A plan whose goal configuration lies outside the range the learned controller was trained on
(`workers.control.sweep`) may not be reachable in closed loop; such a plan is kept only when
no attempt gives one inside it; the planner is handed that range as its preferred goal region
(IK seeds drawn there, solutions inside it ranked first). When every attempt fails, the
`NoPlanError` carries where unknown space blocked the goal configurations (every attempt's
place, gathered into spots, the one most attempts named first: `blocker_spots`), for the reach
to look there and plan again."""

from __future__ import annotations

import numpy as np

from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from server.orchestrator.context import (
    PLANNING,
    JobContext,
    NoPlanError,
    Point,
    ReachFailedError,
)
from server.schemas import JobState
from workers.control.sweep import SweepSpec
from workers.perception.messages import DetectionReply
from workers.planning.messages import decode_reply, encode_request
from workers.planning.problem import Plan, PlannerSettings, PlanningError

RANGE_SLACK = 0.05  # rad (kPa for pressures: the range is 0..100 either way)
SPOT_RADIUS = 0.08  # m: places where unknown space blocks that lie this near are one spot


def controller_range() -> tuple[Array, Array]:
    """(9,) lower and upper actuations of the controller's training sweep."""
    lo, hi = SweepSpec().bounds()
    return lo - RANGE_SLACK, hi + RANGE_SLACK


def within_range(q: Array) -> bool:
    lo, hi = controller_range()
    return bool(np.all((q >= lo) & (q <= hi)))


def blocker_spots(places: list[Point]) -> list[Point]:
    """The attempts' places (world m) where unknown space blocked their goal configurations,
    gathered into spots: each place joins the first spot within `SPOT_RADIUS` of its first
    place, else starts one; each spot is the mean of its places, the spots ordered by how many
    attempts named them (ties: the one named first). Each attempt's search draws other seeds,
    so different attempts are blocked in different places; one spot is one place to look."""
    groups: list[list[Array]] = []
    for p in places:
        q = np.asarray(p, dtype=float)
        home = next((g for g in groups if np.linalg.norm(g[0] - q) <= SPOT_RADIUS), None)
        if home is None:
            groups.append([q])
        else:
            home.append(q)
    order = sorted(range(len(groups)), key=lambda i: (-len(groups[i]), i))
    out: list[Point] = []
    for i in order:
        m = np.mean(groups[i], axis=0)
        out.append((float(m[0]), float(m[1]), float(m[2])))
    return out


async def plan_reach(
    ctx: JobContext, grid: OccupancyGrid, start: Array, detection: DetectionReply
) -> tuple[Plan, GoalCandidate]:
    """The plan to execute and the candidate it reaches; raises `ReachFailedError` when every
    attempt fails."""
    ctx.enter(JobState.PLANNING)
    opts = ctx.request.options
    order = [("standoff", detection.candidates), ("touch", detection.touch)]
    if opts.approach == "touch":
        order.reverse()
    sets = [(n, c) for n, c in order if c]
    fallback: tuple[Plan, GoalCandidate] | None = None
    reasons: list[str] = []
    places: list[Point] = []
    lo, hi = controller_range()
    region = (tuple(lo.tolist()), tuple(hi.tolist()))
    for attempt in range(opts.plan_attempts):
        for name, cands in sets:
            settings = PlannerSettings(
                method=opts.method,
                tau=opts.tau,
                time_budget=(
                    120.0
                    if opts.plan_iterations is not None
                    else min(120.0, opts.time_budget * (1 + attempt))
                ),
                max_iterations=(opts.plan_iterations or 20_000) * (1 + attempt),
                goal_region=region,
                seed=attempt,
            )
            payload = encode_request(grid, start, list(cands), settings)
            timeout = settings.time_budget + ctx.timeouts.plan_margin
            with ctx.timed("planning"):
                data = await ctx.call(PLANNING, "plan", payload, timeout)
            try:
                plan = decode_reply(data)
            except PlanningError as exc:
                reasons.append(exc.reason)
                if exc.look_at is not None:
                    places.append(exc.look_at)
                ctx.emit(
                    "plan_failed",
                    attempt=attempt,
                    candidates=name,
                    reason=exc.reason,
                    message=str(exc),
                    look_at=exc.look_at,
                )
                if exc.reason == "start_infeasible":
                    raise ReachFailedError(
                        f"no plan: the start is infeasible in the grid ({exc})"
                    ) from None
                continue
            ctx.spend_all("worker.planning", plan.timings, skip=("total",))
            cand = cands[plan.goal_index]
            in_range = within_range(plan.waypoints[-1])
            ctx.emit(
                "plan",
                attempt=attempt,
                candidates=name,
                goal_index=plan.goal_index,
                goal=cand.model_dump(),
                # the pose actually planned to: the candidate's, or another of its object's
                # region (`workers.planning.goal_region`) when the candidate's had none
                goal_tip_m=plan.tip_poses[-1, :3, 3].round(4),
                goal_tangent=plan.tip_poses[-1, :3, 2].round(4),
                cost=plan.cost,
                waypoints=plan.n_waypoints,
                tip_positions_m=plan.tip_poses[:, :3, 3].round(4),
                rigid_hits=int(plan.rigid_hits.sum()),
                soft_hits_max=int(plan.soft_hits.max(initial=0)),
                within_controller_range=in_range,
                timings=plan.timings,
            )
            if in_range:
                return plan, cand
            fallback = fallback or (plan, cand)
    if fallback is not None:
        return fallback
    raise NoPlanError(
        f"no plan after {len(reasons)} attempts ({', '.join(sorted(set(reasons)))})",
        blocker_spots(places),
    )
