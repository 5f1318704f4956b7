"""Planning worker messages (hyreach.wire frames): the request carries the occupancy grid as a
uint8 array, the reply the waypoints and their poses as float arrays."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.wire import WireError, pack, unpack
from workers.planning.problem import GoalCandidate, Plan, PlannerSettings, PlanningError

PLAN_REQUEST, PLAN_REPLY = "plan_request", "plan_reply"


class PlanRequest(BaseModel):
    """Body of a plan request; the grid's states travel as the array "grid_states"."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    start: tuple[float, float, float, float, float, float, float, float, float]
    candidates: list[GoalCandidate] = Field(min_length=1, max_length=32)
    settings: PlannerSettings = Field(default_factory=PlannerSettings)
    grid_origin: tuple[float, float, float]
    grid_voxel: float = Field(gt=0, le=0.2)


class PlanReply(BaseModel):
    """Body of a plan reply; on success the arrays hold waypoints (K, 9), tip_poses (K, 4, 4),
    rigid_hits (K,) and soft_hits (K,)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    ok: bool
    reason: str = ""
    message: str = ""
    look_at: tuple[float, float, float] | None = Field(
        None, description="on failure: where unknown space blocked the goal configurations, m"
    )
    cost: float = 0.0
    raw_cost: float = 0.0
    goal_index: int = -1
    iterations: int = 0
    timings: dict[str, float] = Field(default_factory=dict)


def encode_request(
    grid: OccupancyGrid,
    start: Array,
    candidates: list[GoalCandidate],
    settings: PlannerSettings | None = None,
) -> bytes:
    body = PlanRequest(
        start=tuple(float(x) for x in start),
        candidates=candidates,
        settings=settings or PlannerSettings(),
        grid_origin=tuple(grid.origin),
        grid_voxel=grid.voxel,
    )
    return pack(PLAN_REQUEST, body, {"grid_states": grid.states})


def decode_request(data: bytes) -> tuple[PlanRequest, OccupancyGrid]:
    kind, body, arrays = unpack(data)
    if kind != PLAN_REQUEST:
        raise WireError(f"expected a {PLAN_REQUEST}, got {kind!r}")
    req = PlanRequest.model_validate(body)
    states = arrays.get("grid_states")
    if states is None or states.ndim != 3 or states.dtype != np.uint8:
        raise WireError("plan request needs a 3-D uint8 array 'grid_states'")
    return req, OccupancyGrid(states, np.asarray(req.grid_origin), req.grid_voxel)


def encode_reply(plan: Plan | None, error: PlanningError | None = None) -> bytes:
    if plan is None:
        assert error is not None
        rep = PlanReply(ok=False, reason=error.reason, message=str(error), look_at=error.look_at)
        return pack(PLAN_REPLY, rep)
    body = PlanReply(
        ok=True,
        cost=plan.cost,
        raw_cost=plan.raw_cost,
        goal_index=plan.goal_index,
        iterations=plan.iterations,
        timings=plan.timings,
    )
    arrays: dict[str, np.ndarray] = {
        "waypoints": plan.waypoints,
        "tip_poses": plan.tip_poses,
        "rigid_hits": plan.rigid_hits,
        "soft_hits": plan.soft_hits,
    }
    return pack(PLAN_REPLY, body, arrays)


def decode_reply(data: bytes) -> Plan:
    """The plan, or raises the worker's `PlanningError` (with its reason code)."""
    kind, body, arrays = unpack(data)
    if kind != PLAN_REPLY:
        raise WireError(f"expected a {PLAN_REPLY}, got {kind!r}")
    rep = PlanReply.model_validate(body)
    if not rep.ok:
        raise PlanningError(rep.reason, rep.message, rep.look_at)
    return Plan(
        waypoints=arrays["waypoints"],
        tip_poses=arrays["tip_poses"],
        rigid_hits=arrays["rigid_hits"],
        soft_hits=arrays["soft_hits"],
        cost=rep.cost,
        raw_cost=rep.raw_cost,
        goal_index=rep.goal_index,
        iterations=rep.iterations,
        timings=dict(rep.timings),
    )
