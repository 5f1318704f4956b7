"""Goal candidates: where the tip should end and from which direction, as perception hands them
to the planner."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator


def object_extent(dirs: object, radius: float, half_height: float | None = None) -> np.ndarray:
    """How far (m) a goal object reaches from its centre along each unit direction `dirs`
    (N, 3) (world frame): `radius` for a sphere; for an upright object (`half_height` m given)
    the vertical cylinder of that radius and half height, min(radius / |d_xy|, half_height /
    |d_z|). A mug's top lies its half height above the centre, beyond the sphere of its
    horizontal radius, so a tip placed on that sphere from above would be inside it."""
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    if half_height is None:
        return np.full(len(d), float(radius))
    horizontal = np.linalg.norm(d[:, :2], axis=1)
    with np.errstate(divide="ignore"):
        side = np.where(horizontal > 1e-12, radius / horizontal, np.inf)
        cap = np.where(np.abs(d[:, 2]) > 1e-12, half_height / np.abs(d[:, 2]), np.inf)
    return np.asarray(np.minimum(side, cap), dtype=float)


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
    target_half_height: float | None = Field(
        None,
        gt=0,
        le=0.5,
        description="an upright goal object's half height, m: the object is then the vertical "
        "cylinder of `target_radius` (its horizontal radius) and this half height about "
        "`target`; None: the sphere of `target_radius`",
    )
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
