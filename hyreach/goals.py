"""Goal candidates: where the tip should end and from which direction, as perception hands them
to the planner."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator


class GoalCandidate(BaseModel):
    """Where the tip should end: `position` (3,) m in the world, approached along the unit
    `approach` direction (the tip tangent at the goal), within the tolerances."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    position: tuple[float, float, float]
    approach: tuple[float, float, float] = (1.0, 0.0, 0.0)
    position_tolerance: float = Field(0.01, gt=0, le=0.1, description="m")
    target: tuple[float, float, float] | None = Field(
        None, description="centre of the goal object, m (its voxels may be touched freely)"
    )
    target_radius: float = Field(0.0, ge=0, le=0.3, description="goal object radius, m")
    # the tip tangent (the camera's axis) within this of `approach`: under the camera's smaller
    # half field of view (26.8 deg) less the located centre's error, so a reach that ends on
    # the goal has it in view (at 0.6 rad, 34 deg, two development reaches ended touching a goal
    # whose centre was out of view: docs/RESULTS.md, session 11)
    angle_tolerance: float = Field(0.4, gt=0, le=np.pi, description="rad")

    @field_validator("position", "approach", "target")
    @classmethod
    def _finite(cls, v: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
        if v is not None and not np.all(np.isfinite(v)):
            raise ValueError("must be finite numbers")
        return v

    @field_validator("approach")
    @classmethod
    def _unit(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        n = float(np.linalg.norm(v))
        if n < 1e-6:
            raise ValueError("approach must be a non-zero direction")
        return (v[0] / n, v[1] / n, v[2] / n)
