"""Closed-loop execution of a list of tip-pose waypoints with the learned controller.

Each control step: read the tip pose sensor, predict the actuations from (current pose, pose to
reach), pass them through the `SafetyFilter` (reject non-finite, clip, rate-limit), apply, and
repeat until the sensed tip is within tolerance of the waypoint or the step budget is spent.
Only the sensed pose is used (as on hardware), never the simulator's truth.

Goal correction (optional, `goal_correction` > 0, on by default): the network's systematic
error near a goal is cancelled by integral action on the goal it is asked for,
    p_ask <- p_ask + gain (p_goal - p_sensed),
applied only after steps whose command was not rate limited (so that the arm had reached what
was asked; anti-windup) and bounded by `max_correction_m`. With gain 0 this is the paper's
plain loop.

Feedforward (when the planner's actuations come with the waypoints): the planned configuration
of every waypoint is commanded as it is (through the same `SafetyFilter`), so the arm's body
takes the shape the planner checked against the grid, not whichever of the redundant 9-DoF
postures the network prefers for that tip pose; the network then closes the loop on the last
waypoint only, from the planned final configuration, by differences of its predictions (so the
arm keeps the planned posture; see `Executor._refine`).

Grid guard (with a `MotionGuard`, as the service runs it): every move the closed loop
commands off the planned configurations (the network's commands, the refinement's corrections,
the guarded approach's jog) is checked in perception's grid with the planner's checker before
it is sent; one that is not clear is refused, the previous command held, and that loop ends.
The soft segment is judged where the tip pose sensor puts it: displaced from its model by the
sensed tip's offset from the model's tip at the configuration the arm is at.

Self-collision: planned configurations that make the arm collide with itself are refused
before anything moves (`run` raises `SelfCollisionError` naming the waypoint and the colliding
parts), and the `SafetyFilter` refuses any command (the network's, or a rate-limited step
towards a planned configuration) that collides, or whose way from the previous command does,
holding the previous command.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import DEFAULT_ARM, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.errors import SelfCollisionError
from hyreach.se3 import Array, axis_angle_to_matrix, rotation_angle
from hyreach.self_collision import SelfCollision
from sim_backend.protocol import ArmBackend
from workers.control.guarded import GuardedApproach, guarded_approach
from workers.control.model_step import model_step
from workers.control.motion_guard import MotionGuard
from workers.control.policy import Pose2ActPolicy
from workers.control.safety import RateLimits, SafeCommand, SafetyFilter

REFINE_GAIN = 0.8  # share of the network's differential correction applied per step
# how far (rad x6, kPa x3) the refinement may take the actuations from the planned final ones
REFINE_REGION = np.array([0.15] * 6 + [25.0] * 3)
BACKTRACK = (0.5, 0.25)  # shares of a refused closed-loop move tried before it is given up


class ExecutorConfig(BaseModel):
    """Tolerances (sensed), step budgets, rate limits and the goal correction."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    position_tolerance_m: float = Field(0.003, gt=0, description="final waypoint")
    waypoint_tolerance_m: float = Field(0.015, gt=0, description="intermediate waypoints")
    max_steps: int = Field(20, ge=1, description="control steps for the final waypoint")
    max_steps_waypoint: int = Field(6, ge=1, description="for each intermediate waypoint")
    goal_correction: float = Field(0.8, ge=0, le=1.5, description="position integral gain")
    orientation_correction: float = Field(0.0, ge=0, le=1.5, description="rotation gain")
    orientation_tolerance_deg: float | None = Field(
        None, gt=0, description="also require this (final waypoint); None: position only"
    )
    max_correction_m: float = Field(0.08, ge=0)
    rate: RateLimits = Field(default_factory=RateLimits)
    clip_to_training_range: bool = True
    refine: Literal["auto", "network", "model"] = Field(
        "auto",
        description="the last waypoint's closed-loop correction: the network's differences "
        "(`network`), the arm model's local inverse (`model`, `workers.control.model_step`), "
        "or the network where the planned configuration lies in its training range and the "
        "model elsewhere (`auto`)",
    )
    approach: GuardedApproach = Field(
        default_factory=GuardedApproach,
        description="after the last waypoint, advance along its tip tangent until contact "
        "(depth 0: off); see `workers.control.guarded`",
    )


@dataclass
class StepRecord:
    """One control step: sensed error before it (m), what was sent and why it was changed."""

    position_error_m: float
    applied: Array
    note: str


@dataclass
class WaypointResult:
    """Per-waypoint outcome, errors from the sensed pose: metres and degrees."""

    index: int
    reached: bool
    steps: int
    position_error_m: float
    orientation_error_deg: float
    rejected: int = 0
    refused: int = 0  # commands the filter refused (self-collision), the previous one held
    clipped_steps: int = 0
    rate_limited_steps: int = 0
    advanced_m: float = 0.0  # the guarded approach's sensed advance past the waypoint
    contact: bool = False  # the guarded approach ended on a sensed stall (contact)
    trace: list[StepRecord] = field(default_factory=list)


@dataclass
class ExecutionResult:
    waypoints: list[WaypointResult]
    stopped: bool = False

    @property
    def reached(self) -> bool:
        return bool(self.waypoints) and all(w.reached for w in self.waypoints) and not self.stopped

    @property
    def steps(self) -> int:
        return sum(w.steps for w in self.waypoints)


ProgressFn = Callable[[WaypointResult], None]


class Executor:
    """Drives `backend` through waypoints with `policy` (see the module docstring)."""

    def __init__(
        self,
        backend: ArmBackend,
        policy: Pose2ActPolicy,
        config: ExecutorConfig | None = None,
        model: ArmDescription = DEFAULT_ARM,
        guard: MotionGuard | None = None,
    ) -> None:
        self.backend = backend
        self.guard = guard  # checks the closed loop's moves in perception's grid
        self.policy = policy
        self.model = model  # the arm model the planner uses (the guarded approach's jog)
        self.config = config or ExecutorConfig()
        info = backend.describe()
        box = policy.output_range if self.config.clip_to_training_range else (None, None)
        self.self_collision = SelfCollision(model)
        self.filter = SafetyFilter(
            info.lower,
            info.upper,
            self.config.rate,
            box_lower=box[0],
            box_upper=box[1],
            self_collision=self.self_collision,
        )
        # planned configurations: the backend's limits and the rate limits, not the network's box
        self.plan_filter = SafetyFilter(
            info.lower, info.upper, self.config.rate, self_collision=self.self_collision
        )
        self._stop = threading.Event()

    def guarded(self, cmd: SafeCommand, u_prev: Array, T_cur: Array | None = None) -> SafeCommand:
        """`cmd` when there is no guard or its move from `u_prev` (9,) is clear in the grid
        (`MotionGuard`); else the previous command held, refused with the reason. With the
        sensed tip pose `T_cur` (4, 4) at `u_prev`, the soft segment is judged displaced by the
        sensed tip's offset from the model's (`MotionGuard.clear`)."""
        if self.guard is None or cmd.rejected or cmd.refused:
            return cmd
        shift = None
        if T_cur is not None:
            shift = T_cur[:3, 3] - tip_pose(np.asarray(u_prev, float)[None], self.model)[0, :3, 3]
        if self.guard.clear(u_prev, cmd.applied, shift):
            return cmd
        return replace(
            cmd,
            applied=np.asarray(u_prev, float).copy(),
            refused="the move is not clear in perception's grid",
        )

    def guarded_toward(
        self, u_to: object, u_prev: Array, filt: SafetyFilter, T_cur: Array | None = None
    ) -> SafeCommand:
        """The move from `u_prev` (9,) towards the actuations `u_to` (9,) through `filt` and
        the grid guard (`guarded`, with the sensed tip pose `T_cur` at `u_prev`); when the
        guard refuses the whole move, the same move at `BACKTRACK` shares of its length, the
        first that is clear (a correction near the goal often only overshoots what the grid
        leaves clear). The last refusal when none is."""
        cmd = self.guarded(filt(u_to, u_prev), u_prev, T_cur)
        if not cmd.refused or self.guard is None or u_to is None:
            return cmd
        target = np.asarray(u_to, float)
        for share in BACKTRACK:
            shorter = self.guarded(filt(u_prev + share * (target - u_prev), u_prev), u_prev, T_cur)
            if not shorter.refused:
                return shorter
        return cmd

    def stop(self) -> None:
        """Halt at the next control step (thread-safe); also halts the motion in progress."""
        self._stop.set()
        self.backend.stop()

    @property
    def stopped(self) -> bool:
        """Whether a stop was asked for (or a motion reported one)."""
        return self._stop.is_set()

    def run(
        self,
        waypoints: Sequence[Array],
        on_waypoint: ProgressFn | None = None,
        actuations: Array | None = None,
    ) -> ExecutionResult:
        """Follow `waypoints` (each T_world_tip (4, 4), world frame, metres); with the planned
        `actuations` (K, 9) (rad, kPa) of the same waypoints, feed them forward (see the module
        docstring). Raises `SelfCollisionError` before anything moves when a planned
        configuration makes the arm collide with itself."""
        if actuations is not None:
            actuations = np.asarray(actuations, dtype=float)
            if actuations.shape != (len(waypoints), 9) or not np.all(np.isfinite(actuations)):
                raise ValueError(
                    f"actuations must be finite, shape ({len(waypoints)}, 9) like the waypoints;"
                    f" got {actuations.shape}"
                )
            bad = np.flatnonzero(self.self_collision.check(actuations, exact=False).collides)
            if len(bad):
                raise SelfCollisionError(
                    f"planned configuration {bad[0]} of {len(actuations)} makes the arm collide"
                    f" with itself: {self.self_collision.describe(actuations[bad[0]])}; "
                    "refused, nothing moved"
                )
        self._stop.clear()
        js = self.backend.joint_state()
        u_prev = np.r_[js.positions, js.pressures]
        T_cur = self.backend.read_pose().T_world_tip
        results: list[WaypointResult] = []
        for i, T_goal in enumerate(waypoints):
            final = i == len(waypoints) - 1
            T_goal = np.asarray(T_goal, float)
            if actuations is not None:
                res, u_prev, T_cur = self._feed(i, T_goal, actuations[i], u_prev, final)
                if final and not res.reached and not self._stop.is_set():
                    more, u_prev, T_cur = self._refine(i, T_goal, u_prev, T_cur)
                    res = _merged(res, more)
            else:
                res, u_prev, T_cur = self._reach(i, T_goal, u_prev, T_cur, final)
            if final and self.config.approach.depth_m > 0 and not self._stop.is_set():
                out, u_prev, T_cur = guarded_approach(
                    self, res, T_goal, u_prev, T_cur, self.config.approach
                )
                res.advanced_m, res.contact = out.advanced_m, out.contact
                res.position_error_m = float(np.linalg.norm(T_goal[:3, 3] - T_cur[:3, 3]))
            results.append(res)
            if on_waypoint is not None:
                on_waypoint(res)
            if self._stop.is_set():
                return ExecutionResult(results, stopped=True)
        return ExecutionResult(results)

    def _reach(
        self, index: int, T_goal: Array, u_prev: Array, T_cur: Array, final: bool
    ) -> tuple[WaypointResult, Array, Array]:
        cfg = self.config
        tol = cfg.position_tolerance_m if final else cfg.waypoint_tolerance_m
        budget = cfg.max_steps if final else cfg.max_steps_waypoint
        ask = _Ask(T_goal, cfg)
        res = WaypointResult(index, False, 0, np.inf, np.inf)
        last: SafeCommand | None = None
        best = (np.inf, u_prev)
        while True:
            err = T_goal[:3, 3] - T_cur[:3, 3]
            res.position_error_m = float(np.linalg.norm(err))
            res.orientation_error_deg = float(
                np.degrees(rotation_angle(T_cur[:3, :3], T_goal[:3, :3]))
            )
            rot_ok = (
                not final
                or cfg.orientation_tolerance_deg is None
                or res.orientation_error_deg <= cfg.orientation_tolerance_deg
            )
            if res.position_error_m <= tol and rot_ok:
                res.reached = True
                break
            if res.steps >= budget or self._stop.is_set():
                break
            settled_ask = last is not None and not last.rate_limited.any() and not last.rejected
            if res.position_error_m < best[0]:
                best = (res.position_error_m, u_prev)
                ask.remember()
            elif settled_ask and res.position_error_m > 2.0 * best[0] + tol:
                ask.back_off()  # the correction made things worse: return to the best ask
                settled_ask = False
            if settled_ask:
                ask.correct(err, T_goal[:3, :3] @ T_cur[:3, :3].T)
            if res.steps == budget - 1 and res.position_error_m > best[0] + tol:
                last = self.filter(best[1], u_prev)  # last step: go back to the best seen
            else:
                last = self._command(T_cur, ask.T, u_prev)
            last = self.guarded(last, u_prev, T_cur)
            u_prev, T_cur = self.apply(res, last, res.position_error_m)
        return res, u_prev, T_cur

    def apply(
        self, res: WaypointResult, cmd: SafeCommand, error_m: float, note: str = ""
    ) -> tuple[Array, Array]:
        """Send one filtered command, count what the filter changed in `res`, record the step
        (with the sensed error `error_m` before it) and latch a stop the motion reported.
        Returns the applied actuations (9,) and the sensed tip pose (4, 4) after it."""
        res.rejected += int(cmd.rejected)
        res.refused += int(bool(cmd.refused))
        res.clipped_steps += int(cmd.clipped.any())
        res.rate_limited_steps += int(cmd.rate_limited.any())
        report = self.backend.actuate(cmd.applied)
        res.steps += 1
        res.trace.append(StepRecord(error_m, report.applied, (note + cmd.describe()).strip()))
        if report.stopped:
            self._stop.set()
        return report.applied, report.pose.T_world_tip

    def _feed(
        self, index: int, T_goal: Array, u_plan: Array, u_prev: Array, final: bool
    ) -> tuple[WaypointResult, Array, Array]:
        """Command the planned configuration `u_plan` (9,), in rate-limited steps, within the
        waypoint's step budget; the result's errors are the sensed ones against `T_goal`."""
        cfg = self.config
        tol = cfg.position_tolerance_m if final else cfg.waypoint_tolerance_m
        budget = cfg.max_steps if final else cfg.max_steps_waypoint
        res = WaypointResult(index, False, 0, np.inf, np.inf)
        T_cur = self.backend.read_pose().T_world_tip
        while res.steps < budget and not self._stop.is_set():
            cmd = self.plan_filter(u_plan, u_prev)
            err = float(np.linalg.norm(T_goal[:3, 3] - T_cur[:3, 3]))
            u_prev, T_cur = self.apply(res, cmd, err, "feedforward ")
            if cmd.rejected or cmd.refused or not cmd.rate_limited.any():
                break  # the planned configuration is where the arm is now (or was refused)
        res.position_error_m = float(np.linalg.norm(T_goal[:3, 3] - T_cur[:3, 3]))
        res.orientation_error_deg = float(np.degrees(rotation_angle(T_cur[:3, :3], T_goal[:3, :3])))
        res.reached = res.position_error_m <= tol
        return res, u_prev, T_cur

    def _refine(
        self, index: int, T_goal: Array, u_prev: Array, T_cur: Array
    ) -> tuple[WaypointResult, Array, Array]:
        """Close the loop on the last waypoint from the planned configuration without leaving
        its posture: each step moves by the network's *difference* between the actuations it
        predicts for the goal and for staying where the tip is, u + gain (f(T, T_ask) - f(T,
        T)) (the posture-dependent part of its prediction cancels: a learned local inverse),
        with the integral goal correction on the ask, kept within `REFINE_REGION` of the planned
        configuration; it ends after two steps that did not improve on the best, and returns
        to the best configuration seen when that is better."""
        cfg = self.config
        ask = _Ask(T_goal, cfg)
        res = WaypointResult(index, False, 0, np.inf, np.inf)
        best = (np.inf, u_prev, T_cur)
        u_plan = u_prev.copy()
        network = self.refines_with_network(u_plan)
        worse = 0
        while True:
            err = T_goal[:3, 3] - T_cur[:3, 3]
            res.position_error_m = float(np.linalg.norm(err))
            res.orientation_error_deg = float(
                np.degrees(rotation_angle(T_cur[:3, :3], T_goal[:3, :3]))
            )
            if res.position_error_m < best[0]:
                best, worse = (res.position_error_m, u_prev, T_cur), 0
            else:
                worse += 1
            if res.position_error_m <= cfg.position_tolerance_m:
                res.reached = True
                break
            if res.steps >= cfg.max_steps or self._stop.is_set() or worse >= 2:
                break  # budget spent, stopped, or the corrections stopped helping
            if res.steps > 0 and network:
                ask.correct(err, T_goal[:3, :3] @ T_cur[:3, :3].T)
            try:
                if network:
                    pair = self.policy.predict_batch(
                        np.stack([T_cur, T_cur]), np.stack([ask.T, T_cur])
                    )
                    u_new = u_prev + REFINE_GAIN * (pair[0] - pair[1])
                else:  # the model's Jacobian on the sensed error: already a feedback step
                    u_new = u_prev + REFINE_GAIN * model_step(u_prev, err, self.model)
                step: object = np.clip(u_new, u_plan - REFINE_REGION, u_plan + REFINE_REGION)
            except (RuntimeError, ValueError, FloatingPointError, np.linalg.LinAlgError):
                step = None
            cmd = self.guarded_toward(step, u_prev, self.plan_filter, T_cur)
            u_prev, T_cur = self.apply(res, cmd, res.position_error_m)
            if cmd.refused:
                break  # the correction would leave what the grid says is clear: hold here
        for _ in range(4):  # back to the best configuration seen (rate-limited steps)
            if res.reached or best[0] >= res.position_error_m - 1e-4 or self._stop.is_set():
                break
            cmd = self.plan_filter(best[1], u_prev)
            u_prev, T_cur = self.apply(res, cmd, res.position_error_m, "back to the best ")
            res.position_error_m = float(np.linalg.norm(T_goal[:3, 3] - T_cur[:3, 3]))
            if not cmd.rate_limited.any():
                break
        return res, u_prev, T_cur

    def refines_with_network(self, u_plan: Array) -> bool:
        """Whether the last waypoint's correction from the planned configuration `u_plan`
        (9,) uses the network (see `ExecutorConfig.refine`): under `auto`, when `u_plan` lies
        in the network's training range."""
        if self.config.refine != "auto":
            return self.config.refine == "network"
        lo, hi = self.policy.output_range
        return bool(np.all(u_plan >= lo) and np.all(u_plan <= hi))

    def _command(self, T_cur: Array, T_ask: Array, u_prev: Array) -> SafeCommand:
        try:
            predicted: object = self.policy.predict(T_cur, T_ask)
        except (RuntimeError, ValueError, FloatingPointError):
            predicted = None  # a failing network is a rejected prediction, never an arm command
        return self.filter(predicted, u_prev)


def _merged(first: WaypointResult, then: WaypointResult) -> WaypointResult:
    """One waypoint's result from its feedforward part and the closed loop that followed."""
    then.steps += first.steps
    then.rejected += first.rejected
    then.refused += first.refused
    then.clipped_steps += first.clipped_steps
    then.rate_limited_steps += first.rate_limited_steps
    then.trace = first.trace + then.trace
    return then


def _fractional(R: Array, gain: float) -> Array:
    """R^gain (3, 3): the rotation about R's axis by gain times its angle."""
    angle = rotation_angle(np.eye(3), R)
    if angle < 1e-9:
        return np.eye(3)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    n = float(np.linalg.norm(axis))
    if n < 1e-9:  # angle near pi: leave the ask as it is
        return np.eye(3)
    return axis_angle_to_matrix(axis / n * angle * gain)


class _Ask:
    """The pose the network is asked to reach: the goal plus the integral correction, with the
    best ask so far kept for backing off (gain halves on every back-off)."""

    def __init__(self, T_goal: Array, cfg: ExecutorConfig) -> None:
        self.T_goal = T_goal
        self.T = T_goal.copy()
        self.cfg = cfg
        self.gain = cfg.goal_correction
        self.rot_gain = cfg.orientation_correction
        self._best = self.T.copy()

    def remember(self) -> None:
        self._best = self.T.copy()

    def back_off(self) -> None:
        self.T = self._best.copy()
        self.gain *= 0.5
        self.rot_gain *= 0.5

    def correct(self, err: Array, R_err: Array) -> None:
        """`err` (3,) goal minus sensed position (m); `R_err` = R_goal R_sensed^T."""
        corr = self.T[:3, 3] - self.T_goal[:3, 3] + self.gain * err
        n = float(np.linalg.norm(corr))
        if n > self.cfg.max_correction_m:
            corr *= self.cfg.max_correction_m / n
        self.T[:3, 3] = self.T_goal[:3, 3] + corr
        if self.rot_gain > 0:
            self.T[:3, :3] = _fractional(R_err, self.rot_gain) @ self.T[:3, :3]
