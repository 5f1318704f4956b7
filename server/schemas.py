"""The gateway's schema families: `ReachRequest` in, `ReachJob` and `ReachEvent` out."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator

ARM_ID = r"^[A-Za-z0-9_\-]{1,64}$"
GOAL_TEXT = r"^[^\x00-\x1f\x7f]*[^\s\x00-\x1f\x7f][^\x00-\x1f\x7f]*$"


def _integral(v: object) -> object:
    """JSON numbers like 9.0 are integers too (the models are strict otherwise)."""
    return int(v) if isinstance(v, float) and v.is_integer() else v


Int = Annotated[int, BeforeValidator(_integral)]


class JobState(StrEnum):
    QUEUED = "QUEUED"
    EXPLORING = "EXPLORING"
    RECONSTRUCTING = "RECONSTRUCTING"
    DETECTING = "DETECTING"
    PLANNING = "PLANNING"
    EXECUTING = "EXECUTING"
    DONE = "DONE"
    FAILED = "FAILED"
    CANCELLED = "CANCELLED"

    @property
    def terminal(self) -> bool:
        return self in (JobState.DONE, JobState.FAILED, JobState.CANCELLED)


class ReachOptions(BaseModel):
    """How to reach: the planner's method and tau, its time budget, exploration bounds."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    method: Literal["ours", "no-shape", "rigid-only"] = "ours"
    tau: Int = Field(6, ge=0, le=50, description="soft backbone samples allowed in contact")
    time_budget: float = Field(4.0, gt=0, le=120, description="planning budget per attempt, s")
    # constraints before the integral coercion, so the JSON schema says minimum / maximum
    plan_iterations: (
        Annotated[int, Field(ge=100, le=200_000), BeforeValidator(_integral)] | None
    ) = Field(
        None,
        description="bound each planning attempt by this many RRT* iterations (times the "
        "attempt number) instead of by time_budget (then 120 s, a safety net only): the plan "
        "no longer depends on how loaded the machine is, so a run reproduces; evaluation "
        "runs set it",
    )
    views: Int = Field(16, ge=1, le=24, description="initial exploration viewpoints")
    extra_views: Int = Field(6, ge=1, le=24, description="next-best views per extra round")
    explore_rounds: Int = Field(2, ge=0, le=5, description="extra rounds when not found")
    correction_rounds: Int = Field(
        1,
        ge=0,
        le=3,
        description="after a final check that refused DONE: approaches again from where the "
        "arm is, to the goal where the tip camera located it (or to the same goal when the tip "
        "ended off the plan's end), each followed by the final check again",
    )
    look_rounds: Int = Field(
        4,
        ge=0,
        le=4,
        description="after no plan: rounds of next-best views aimed where unknown space "
        "blocked the goal configurations, each followed by planning again",
    )
    plan_attempts: Int = Field(3, ge=1, le=8, description="planning attempts (replans)")
    operator_guarantee: bool | None = Field(
        None,
        description="count space no camera view covered as free (the operator keeps the "
        "workspace outside the scene clear); null: on for simulated arms, off for hardware, "
        "where unseen space stays unknown and the rigid links keep out of it",
    )
    approach: Literal["touch", "standoff"] = Field(
        "standoff",
        description="the goal poses planned first: 'standoff' (1 cm off the estimated "
        "surface, then the guarded approach) or 'touch' (4 mm into it: the plan itself ends "
        "touching); the other set is the fallback",
    )
    guarded_approach_m: float = Field(
        0.02,
        ge=0,
        le=0.05,
        description="after a stand-off goal, advance the tip up to this far (m) along the "
        "approach direction, stopping where the pose sensor shows it stalls (contact); 0: off",
    )
    feedforward: bool = Field(
        True,
        description="execute the planned configurations (the arm takes the shape the planner "
        "checked) and close the loop on the last waypoint; false: the paper's closed loop on "
        "tip poses alone",
    )
    idempotency_key: str | None = Field(None, min_length=1, max_length=128)
    score_object: str | None = Field(
        None,
        min_length=1,
        max_length=64,
        pattern=GOAL_TEXT,
        description="evaluation only (simulated arms serving `truth`): the goal object's name "
        "in the scene; the result is then scored from the simulator's truth. No decision "
        "reads it.",
    )


class ReachRequest(BaseModel):
    """A reach: the goal in plain words on arm `arm_id`. `scene` (simulated arms only) resets
    the arm first into the scene the arm node knows by that name (a file of its scenes
    directory, else a built-in; never a path), randomised by `seed`."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    goal: str = Field(min_length=1, max_length=200, pattern=GOAL_TEXT, examples=["the red apple"])
    arm_id: str = Field("arm0", pattern=ARM_ID)
    scene: str | None = Field(None, pattern=r"^[A-Za-z0-9_\-]{1,64}$")
    seed: Int = Field(0, ge=0, le=2**31 - 1)
    options: ReachOptions = Field(default_factory=ReachOptions)

    @field_validator("goal")
    @classmethod
    def _text(cls, v: str) -> str:
        if any(0xD800 <= ord(c) <= 0xDFFF for c in v):
            raise ValueError("the goal text contains unpaired surrogates")
        return v.strip()


class ReachResult(BaseModel):
    """The outcome the final event carries. Errors are from the tip pose sensor and the
    perceived target (what the robot knows). The scoring fields (sr_2cm .. soft_contacts) come
    from the simulator's truth and are set only when the request named `score_object` and the
    arm serves `truth` (evaluation); None otherwise."""

    model_config = ConfigDict(extra="forbid")

    reached: bool
    reason: str = ""
    tip_error_m: float | None = Field(None, description="sensed tip to the final waypoint")
    target_distance_m: float | None = Field(
        None, description="sensed tip to the perceived target's surface"
    )
    tip_position_m: tuple[float, float, float] | None = None
    target_position_m: tuple[float, float, float] | None = None
    views: int = 0
    plan_cost: float | None = None
    waypoints: int = 0
    sr_2cm: bool | None = Field(None, description="truth: within 2 cm of the surface, visible")
    sr_touch: bool | None = Field(None, description="truth: the tip touches the goal")
    trans_err_cm: float | None = Field(None, description="truth: final tip to goal surface")
    init_delta_cm: float | None = Field(None, description="truth: start tip to goal surface")
    rigid_contacts: int | None = Field(None, description="truth: motions with rigid contact")
    soft_contacts: int | None = Field(None, description="truth: motions with soft contact")
    scored_object: str | None = None
    timings_s: dict[str, float] = Field(
        default_factory=dict, description="seconds in each timed section, summed over rounds"
    )
    profile_s: dict[str, dict[str, float]] = Field(
        default_factory=dict,
        description="inside each section of timings_s, seconds by part: `call.<kind>.<verb>` "
        "a worker call's wall time at the gateway, `worker.<kind>.<part>` what the worker "
        "measured inside it, `arm.<verb>` the arm's calls, `other` the rest (the gateway's own "
        "work: PNG encoding, storing, events)",
    )


class ReachJob(BaseModel):
    model_config = ConfigDict(extra="forbid")

    id: str
    state: JobState
    request: ReachRequest
    created: float
    updated: float
    reason: str = ""
    result: ReachResult | None = None
    last_seq: int = 0
    url: str = Field(description="this job's path")
    events_url: str = Field(description="its WebSocket event stream")


class JobPage(BaseModel):
    model_config = ConfigDict(extra="forbid")

    items: list[ReachJob]
    total: int
    offset: int
    limit: int


EventType = Literal[
    "state",
    "arm_reset",
    "viewpoints",
    "view",
    "reconstruction",
    "detection",
    "plan",
    "plan_failed",
    "look_again",
    "correcting",
    "correction_failed",
    "waypoint",
    "execution",
    "final_check",
    "worker_failover",
    "artifact",
    "score",
    "final",
]


class ReachEvent(BaseModel):
    """One event of a job: `seq` counts from 1 per job, gap-free, in the order written."""

    model_config = ConfigDict(extra="forbid")

    job_id: str
    seq: int
    time: float
    type: EventType
    data: dict[str, Any] = Field(default_factory=dict)


class WorkersReply(BaseModel):
    model_config = ConfigDict(extra="forbid")

    workers: dict[str, list[str]] = Field(description="kind -> live worker ids")


class StopReply(BaseModel):
    model_config = ConfigDict(extra="forbid")

    arm_id: str
    job_id: str | None = None
    control_workers_stopped: int = 0
    arm_stopped: bool = False


class Health(BaseModel):
    model_config = ConfigDict(extra="forbid")

    status: Literal["ok", "not_ready"]
    checks: dict[str, bool] = Field(default_factory=dict)
    missing: list[str] = Field(
        default_factory=list, description="worker kinds a reach needs with no live worker"
    )


class ErrorBody(BaseModel):
    model_config = ConfigDict(extra="forbid")

    detail: str


class FieldError(BaseModel):
    model_config = ConfigDict(extra="forbid")

    loc: list[str | int] = Field(description="where: ['body', 'goal'], say")
    msg: str
    type: str


class FieldErrors(BaseModel):
    """A 422: what is wrong with the request, field by field."""

    model_config = ConfigDict(extra="forbid")

    detail: list[FieldError]
