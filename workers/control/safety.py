"""The safety filter between the network and the arm: nothing the network says reaches an arm
unvalidated. In order:

1. non-finite prediction (NaN, inf) -> rejected: the previous command is held, and flagged;
2. clip into the operating box (the range the network was trained on, within the backend's
   limits), flagged per actuation;
3. rate limit: each joint moves at most `max_joint_step` rad and each pressure at most
   `max_pressure_step` kPa from the previous command, per control step;
4. `hyreach.actuation.clip_actuation` against the backend's own limits, a last validation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.actuation import ACTUATION_NAMES, clip_actuation, validate_actuation
from hyreach.arm_description import N_ACTUATIONS, N_JOINTS
from hyreach.se3 import Array


class RateLimits(BaseModel):
    """Largest change of the command per control step."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    max_joint_step: float = Field(0.3, gt=0, description="rad per step, every joint")
    max_pressure_step: float = Field(40.0, gt=0, description="kPa per step, every chamber")

    def vector(self) -> Array:
        """(9,) per-actuation step bound."""
        return np.r_[
            np.full(N_JOINTS, self.max_joint_step),
            np.full(N_ACTUATIONS - N_JOINTS, self.max_pressure_step),
        ]


@dataclass(frozen=True)
class SafeCommand:
    """What the filter lets through: `applied` (9,) plus why it differs from the prediction."""

    applied: Array
    rejected: bool
    clipped: Array
    rate_limited: Array

    def describe(self) -> str:
        parts = ["non-finite prediction rejected, previous command held"] if self.rejected else []
        for label, mask in (("clipped", self.clipped), ("rate limited", self.rate_limited)):
            if mask.any():
                names = ", ".join(ACTUATION_NAMES[i] for i in np.flatnonzero(mask))
                parts.append(f"{label}: {names}")
        return "; ".join(parts)


class SafetyFilter:
    """Validates, clips and rate-limits predicted actuations (9,) (rad, kPa).

    `lower`/`upper` (9,) are the backend's limits (`describe().lower/upper`); `box_lower` /
    `box_upper` (9,) the operating box (defaults to the limits); the box is intersected with
    the limits."""

    def __init__(
        self,
        lower: Array,
        upper: Array,
        limits: RateLimits | None = None,
        box_lower: Array | None = None,
        box_upper: Array | None = None,
    ) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.box_lower = np.maximum(self.lower, self.lower if box_lower is None else box_lower)
        self.box_upper = np.minimum(self.upper, self.upper if box_upper is None else box_upper)
        if np.any(self.box_lower > self.box_upper):
            raise ValueError("operating box does not intersect the actuation limits")
        self.rate = limits or RateLimits()
        self._step = self.rate.vector()

    def __call__(self, predicted: object, previous: Array) -> SafeCommand:
        """Filter `predicted` (anything; should be (9,)) given the last command sent (9,)."""
        prev = validate_actuation(previous)
        none = np.zeros(N_ACTUATIONS, dtype=bool)
        try:
            u = np.asarray(predicted, dtype=float).reshape(N_ACTUATIONS)
        except (TypeError, ValueError):
            return SafeCommand(prev.copy(), True, none, none)
        if not np.all(np.isfinite(u)):
            return SafeCommand(prev.copy(), True, none, none)
        boxed = np.clip(u, self.box_lower, self.box_upper)
        limited = np.clip(boxed, prev - self._step, prev + self._step)
        final = clip_actuation(limited, self.lower, self.upper)
        return SafeCommand(
            applied=final.applied,
            rejected=False,
            clipped=(boxed != u) | final.clipped,
            rate_limited=limited != boxed,
        )
