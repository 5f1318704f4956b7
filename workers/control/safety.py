"""The safety filter between the network and the arm: nothing the network says reaches an arm
unvalidated. In order:

1. non-finite prediction (NaN, inf) -> rejected: the previous command is held, and flagged;
2. clip into the operating box (the range the network was trained on, within the backend's
   limits), flagged per actuation;
3. rate limit: each joint moves at most `max_joint_step` rad and each pressure at most
   `max_pressure_step` kPa from the previous command, per control step;
4. `hyreach.actuation.clip_actuation` against the backend's own limits, a last validation;
5. self-collision (`hyreach.self_collision`, when the filter has the arm's model): the command,
   and the straight actuation-space line to it from the previous command (every `SELF_STEP` m
   of motion), must keep the arm's capsules apart. A command that does not is refused before
   anything moves: the previous command is held and `SafeCommand.refused` names the colliding
   parts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.actuation import ACTUATION_NAMES, clip_actuation, validate_actuation
from hyreach.arm_description import N_ACTUATIONS, N_JOINTS
from hyreach.se3 import Array
from hyreach.self_collision import SelfCollision

SELF_STEP = 0.01  # m: no point of the arm moves farther between two self-checked configurations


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
    """What the filter lets through: `applied` (9,) plus why it differs from the prediction;
    `refused` says why a command was refused (the previous one held), empty when it was not."""

    applied: Array
    rejected: bool
    clipped: Array
    rate_limited: Array
    refused: str = ""

    def describe(self) -> str:
        parts = ["non-finite prediction rejected, previous command held"] if self.rejected else []
        if self.refused:
            parts.append(f"refused, previous command held: {self.refused}")
        for label, mask in (("clipped", self.clipped), ("rate limited", self.rate_limited)):
            if mask.any():
                names = ", ".join(ACTUATION_NAMES[i] for i in np.flatnonzero(mask))
                parts.append(f"{label}: {names}")
        return "; ".join(parts)


class SafetyFilter:
    """Validates, clips and rate-limits predicted actuations (9,) (rad, kPa).

    `lower`/`upper` (9,) are the backend's limits (`describe().lower/upper`); `box_lower` /
    `box_upper` (9,) the operating box (defaults to the limits); the box is intersected with
    the limits. With `self_collision` (the arm's capsule model) every command is also checked
    against self-collision (step 5 of the module docstring)."""

    def __init__(
        self,
        lower: Array,
        upper: Array,
        limits: RateLimits | None = None,
        box_lower: Array | None = None,
        box_upper: Array | None = None,
        self_collision: SelfCollision | None = None,
    ) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.box_lower = np.maximum(self.lower, self.lower if box_lower is None else box_lower)
        self.box_upper = np.minimum(self.upper, self.upper if box_upper is None else box_upper)
        if np.any(self.box_lower > self.box_upper):
            raise ValueError("operating box does not intersect the actuation limits")
        self.rate = limits or RateLimits()
        self._step = self.rate.vector()
        self.self_collision = self_collision
        if self_collision is not None:  # m of motion per unit of each actuation (a bound)
            arm = self_collision.arm
            length = float(np.abs(arm.dh[:, :2]).sum() + arm.rigid.mount_length + arm.soft.length)
            per_kpa = 2.0 * arm.soft.length / arm.soft.pressure_max
            self._per_unit = np.r_[np.full(N_JOINTS, length), np.full(3, per_kpa)]

    def self_collision_of(self, u: Array, previous: Array | None = None) -> str:
        """The colliding parts (`SelfCollision.describe`) of configuration `u` (9,), or of the
        first configuration that collides on the straight line to it from `previous` (9,);
        empty when the arm keeps clear of itself (or the filter has no model)."""
        sc = self.self_collision
        if sc is None:
            return ""
        u = np.asarray(u, dtype=float)
        line = u[None]
        if previous is not None:
            prev = np.asarray(previous, dtype=float)
            n = int(np.ceil(float(np.abs(u - prev) @ self._per_unit) / SELF_STEP))
            line = prev + np.linspace(0.0, 1.0, max(n, 1) + 1)[1:, None] * (u - prev)
        hit = np.flatnonzero(sc.check(line, exact=False).collides)
        if not len(hit):
            return ""
        where = "" if hit[0] == len(line) - 1 else f" on the way, {hit[0] + 1}/{len(line)}"
        return f"self-collision{where}: {sc.describe(line[hit[0]])}"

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
        clipped, rate_limited = (boxed != u) | final.clipped, limited != boxed
        refused = self.self_collision_of(final.applied, prev)
        if refused:
            return SafeCommand(prev.copy(), False, clipped, rate_limited, refused)
        return SafeCommand(final.applied, False, clipped, rate_limited)
