"""The guarded final approach: from a stand-off goal, advance the tip along its approach
direction (the goal's tip tangent) in small steps, and stop as soon as it stops progressing.

A plan ends a centimetre off the perceived surface, so the rigid and soft checks hold at its
end; the last centimetres to the object are made by the closed loop, one increment at a time.
Contact is read from what the robot senses and commands, never from the simulator: each step
asks the tip to move `step_m` further along the approach, a Cartesian jog of the rigid joints
on the arm model (`jog`: the soft segment keeps its shape), and when the sensed tip advances
less than `stall_share` of what was asked on `stall_steps` steps in a row, something is in the
way: the approach ends there, touching, without pressing on (pressing bends the soft tip off
sideways). When the sensed tip slides more than `max_slip_m` off the line it is asked along,
the tip is touching and deflecting: the last step is undone and the approach ends there. It
also ends at `depth_m` beyond the goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.ik import solve_ik
from hyreach.se3 import Array

if TYPE_CHECKING:
    from workers.control.executor import Executor, WaypointResult

# how far (rad x6, kPa x3) the approach may take the actuations from where it began, and in
# one step (a few mm of tip motion need a few mrad)
REGION = np.array([0.2] * 6 + [0.0] * 3)
STEP_RAD = 0.03


def jog(model: ArmDescription, u: Array, dp: Array, lower: Array, upper: Array) -> Array:
    """Actuations (9,) that move the model tip by `dp` (3,) m (world frame) from `u` (9,) with
    its tangent kept, by the rigid joints alone (the pressures, so the soft segment's shape,
    stay): damped least squares on the model from `u`, each joint within `STEP_RAD` of it and
    within [lower, upper] (9,). The model's tip is off the real one by its calibration error,
    but its Jacobian over a few millimetres is the rigid arm's own."""
    T = tip_pose(u[None], model)[0]
    lo = np.maximum(np.r_[u[:N_JOINTS] - STEP_RAD, u[N_JOINTS:]], lower)
    hi = np.minimum(np.r_[u[:N_JOINTS] + STEP_RAD, u[N_JOINTS:]], upper)
    lo[N_JOINTS:] = hi[N_JOINTS:] = u[N_JOINTS:]
    sol, _, _ = solve_ik(model, T[:3, 3] + dp, T[:3, 2], u[None], lo, hi, iterations=30)
    return sol[0]


class GuardedApproach(BaseModel):
    """How far and in what steps the tip advances past a stand-off goal; distances in metres."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    depth_m: float = Field(0.0, ge=0.0, le=0.05, description="at most this far past the goal")
    step_m: float = Field(0.004, gt=0.0005, le=0.02, description="asked further per step")
    stall_share: float = Field(0.35, gt=0.0, lt=1.0, description="sensed/asked = stalled")
    stall_steps: int = Field(2, ge=1, le=5, description="stalled steps in a row = contact")
    max_steps: int = Field(16, ge=1, le=60, description="control steps at most")
    max_slip_m: float = Field(
        0.008, gt=0.0, le=0.05, description="sideways off the approach line = deflected"
    )


@dataclass
class ApproachOutcome:
    """What the approach did: sensed advance along the approach (m), whether it ended on
    contact, and the control steps it took."""

    advanced_m: float
    contact: bool
    steps: int


def guarded_approach(
    ex: Executor,
    res: WaypointResult,
    T_goal: Array,
    u_prev: Array,
    T_cur: Array,
    cfg: GuardedApproach,
) -> tuple[ApproachOutcome, Array, Array]:
    """Advance from the sensed pose `T_cur` (4, 4) at actuations `u_prev` (9,) along the tip
    tangent of `T_goal` (4, 4) (world frame) per `cfg`, jogging on the executor's arm model
    through its plan filter; the steps are counted in `res`. Returns the outcome, the applied
    actuations and the sensed tip pose after it."""
    a = T_goal[:3, 2] / np.linalg.norm(T_goal[:3, 2])
    p0 = T_cur[:3, 3].copy()
    u0 = u_prev.copy()
    stalled = steps = 0
    contact = False
    asked = 0.0  # m along a, from p0
    while steps < cfg.max_steps and not ex.stopped:
        done = float((T_cur[:3, 3] - p0) @ a)
        if done >= cfg.depth_m - 1e-4:
            break
        asked = min(max(asked, done) + cfg.step_m, cfg.depth_m)
        T_ask = T_goal.copy()
        T_ask[:3, 3] = p0 + asked * a + _lateral(T_goal[:3, 3] - p0, a)
        step = jog(ex.model, u_prev, T_ask[:3, 3] - T_cur[:3, 3], u0 - REGION, u0 + REGION)
        before, u_before = T_cur[:3, 3].copy(), u_prev
        cmd = ex.guarded_toward(step, u_prev, ex.plan_filter, T_cur)
        u_prev, T_cur = ex.apply(
            res, cmd, float(np.linalg.norm(T_goal[:3, 3] - before)), "approach "
        )
        steps += 1
        if cmd.refused:  # the jog would collide with the arm itself or leave what the grid says
            break  # is clear: no stall, no contact
        if np.linalg.norm(_lateral(T_cur[:3, 3] - T_ask[:3, 3], a)) > cfg.max_slip_m:
            # the tip slides off the line: it is touching and deflecting; step back, stop
            u_prev, T_cur = ex.apply(res, ex.plan_filter(u_before, u_prev), 0.0, "approach back ")
            contact = True
            break
        want = asked - float((before - p0) @ a)
        got = float((T_cur[:3, 3] - before) @ a)
        if want > 1e-3 and got < cfg.stall_share * want:
            stalled += 1
            if stalled >= cfg.stall_steps:
                contact = True
                break
        else:
            stalled = 0
    advanced = float((T_cur[:3, 3] - p0) @ a)
    return ApproachOutcome(advanced, contact, steps), u_prev, T_cur


def _lateral(offset: Array, a: Array) -> Array:
    """The part (3,) of `offset` (3,) across the unit direction `a`: the approach keeps the
    goal's line, so any sideways error from the stand-off is corrected on the way in."""
    return offset - (offset @ a) * a


__all__ = ["ApproachOutcome", "GuardedApproach", "guarded_approach"]
