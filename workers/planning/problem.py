"""Planning problems and results: goal candidates, the planner's settings, plans, failures."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hyreach.approach import CARVE_MARGIN
from hyreach.errors import HyReachError
from hyreach.goals import GoalCandidate as GoalCandidate  # re-exported
from hyreach.se3 import Array

Method = Literal["ours", "no-shape", "rigid-only"]
Vec9 = tuple[float, float, float, float, float, float, float, float, float]
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)


class PlanningError(HyReachError):
    """No plan: `reason` is a short code the orchestrator can act on ("start_infeasible",
    "no_goal_configuration", "budget_exhausted"); the message says it for a person; `look_at`
    (world m), when set, is where unknown space blocked the goal configurations most: a view
    of it may turn it into free space."""

    def __init__(
        self, reason: str, message: str, look_at: tuple[float, float, float] | None = None
    ) -> None:
        super().__init__(message)
        self.reason = reason
        self.look_at = look_at


class PlannerSettings(BaseModel):
    """RRT* settings. Distances are in the configuration metric: radians for joints, and
    `pressure_weight` per kPa for the chamber pressures."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    method: Method = "ours"
    tau: int = Field(6, ge=0, le=50, description="soft backbone samples allowed in contact")
    soft_unknown: Literal["occupied", "free"] = Field(
        "free",
        description="how unknown voxels count for the soft segment (the rigid links always "
        "count them as occupied): free, since it may touch and complies; occupied, to keep it "
        "in observed space too",
    )
    soft_contact: Literal["points", "tube"] = Field(
        "tube",
        description="tube: samples within the segment's radius of an occupied voxel count "
        "against tau and none may lie inside one; points: backbone points in occupied voxels "
        "(the paper's Eq. 2)",
    )
    carve_margin: float = Field(
        CARVE_MARGIN,
        ge=0,
        le=0.05,
        description="m beyond a goal object's radius that the soft segment may touch freely "
        "(covers the target's localisation error; the rigid links still keep clear)",
    )
    time_budget: float = Field(2.0, gt=0, le=120, description="IK + search, s")
    max_iterations: int = Field(20000, ge=1)
    step: float = Field(0.25, gt=0, description="steering step, metric units")
    edge_resolution: float = Field(0.02, gt=0, description="edge check spacing, metric units")
    goal_bias: float = Field(0.1, ge=0, le=1)
    rewire_factor: float = Field(1.5, gt=0)
    refine_iterations: int = Field(40, ge=0, description="iterations after the first solution")
    shortcut_rounds: int = Field(60, ge=0)
    pressure_weight: float = Field(0.01, gt=0, description="metric units per kPa")
    joint_margin: tuple[float, float, float, float, float, float] = (1.6,) * 6
    ik_seeds: int = Field(24, ge=1)
    goal_region: tuple[Vec9, Vec9] | None = Field(
        None,
        description="(lower, upper) actuations (rad, kPa) where goal configurations are "
        "preferred, e.g. the range the learned controller was trained on: a third of the IK "
        "seeds are drawn there and solutions inside it rank first",
    )
    seed: int = 0

    @model_validator(mode="after")
    def _region_ordered(self) -> PlannerSettings:
        if self.goal_region is not None:
            lo, hi = (np.asarray(b, float) for b in self.goal_region)
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
                raise ValueError("goal_region must be finite (lower, upper) with lower <= upper")
        return self


@dataclass(frozen=True)
class Plan:
    """A feasible path: `waypoints` (K, 9) actuations (rad, kPa) from the start to a goal
    configuration, their model tip poses `tip_poses` (K, 4, 4), rigid and soft contact counts per
    waypoint, the path cost (metric units), which goal candidate it reaches, and timings (s)."""

    waypoints: Array
    tip_poses: Array
    rigid_hits: NDArray[np.int32]
    soft_hits: NDArray[np.int32]
    cost: float
    raw_cost: float
    goal_index: int
    iterations: int
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def n_waypoints(self) -> int:
        return int(self.waypoints.shape[0])
