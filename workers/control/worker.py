"""The control worker: executes tip-pose waypoints on an arm over zenoh with the learned
controller, publishing progress per waypoint.

Verbs on `hyreach/control/<id>/<verb>` (token `hyreach/workers/control/<id>`):
- `execute`: body {arm_id, config (ExecutorConfig), guard (GuardSpec, optional)}, array
  waypoints (K, 4, 4) world T_world_tip, optional array actuations (K, 9) (rad, kPa: the
  planner's configurations of the waypoints, fed forward; see `workers.control.executor`),
  with a guard the array grid_states (X, Y, Z) uint8 (perception's grid, in which the closed
  loop's moves are checked; `workers.control.motion_guard`) -> `execution_result` {reached,
  stopped, steps, waypoints: [{index, reached, steps, position_error_m, orientation_error_deg}]};
  one execution at a time per arm.
  With `owner` (an owner key, `workers.runtime.lease`) the worker follows the owner's liveliness
  token and aborts the moment it drops (halting the arm's motion, sending no more), and moves
  the arm under that lease; an owner that is not live is refused.
- `stop`: body {arm_id} -> halts that execution at its next control step (and the arm's motion).
Progress: a `waypoint_progress` frame put on `hyreach/control/<id>/progress` after each
waypoint. The arm is reached only through `ZenohArm`: the worker never imports the simulator.
Logs (`workers.runtime.logs`): `execution.started`, `execution.ended` (reached, stopped,
aborted, duration), `execution.stop`, `execution.aborted` (its owner went away).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time

import numpy as np
import zenoh
from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import DEFAULT_ARM
from hyreach.errors import BackendError, HyReachError
from hyreach.wire import WireError, pack, unpack
from workers.arm.proxy import ZenohArm
from workers.control.executor import ExecutionResult, Executor, ExecutorConfig, WaypointResult
from workers.control.motion_guard import GuardSpec, MotionGuard
from workers.control.policy import Pose2ActPolicy
from workers.runtime import logs
from workers.runtime.lease import OWNER_PATTERN, OwnerWatch, job_of
from workers.runtime.node import WorkerNode

log = logging.getLogger(__name__)
KIND = "control"
MAX_WAYPOINTS = 500
ABORT_SETTLE_S = 5.0  # s: how long an aborted execution's motion in flight is stopped


class ExecuteRequest(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    arm_id: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    config: ExecutorConfig = Field(default_factory=ExecutorConfig)
    owner: str | None = Field(
        None,
        pattern=OWNER_PATTERN,
        description="the owner lease it runs under (workers.runtime.lease): followed, the "
        "execution aborts the moment its token drops; None: unsupervised (tests, tools)",
    )
    guard: GuardSpec | None = Field(
        None, description="check the closed loop's moves in the grid sent as 'grid_states'"
    )


def _summary(w: WaypointResult) -> dict[str, object]:
    return {
        "index": w.index,
        "reached": w.reached,
        "steps": w.steps,
        "position_error_m": w.position_error_m,
        "orientation_error_deg": w.orientation_error_deg,
        "advanced_m": w.advanced_m,
        "contact": w.contact,
        "rejected": w.rejected,
        "refused": w.refused,
        "clipped_steps": w.clipped_steps,
        "rate_limited_steps": w.rate_limited_steps,
        # per control step: the sensed error before it (m) and what the filter or guard did
        "trace": [[round(float(t.position_error_m), 5), t.note] for t in w.trace],
    }


class ControlService:
    """The verb handlers (testable with scripted messages and any zenoh session)."""

    def __init__(
        self, session: zenoh.Session, worker_id: str, policy: Pose2ActPolicy | None = None
    ) -> None:
        self.session = session
        self.policy = policy or Pose2ActPolicy.load()
        self._progress = session.declare_publisher(f"hyreach/{KIND}/{worker_id}/progress")
        self._lock = threading.Lock()
        self._running: dict[str, Executor] = {}

    def execute(self, data: bytes) -> bytes:
        kind, body, arrays = unpack(data)
        if kind != "execute":
            raise WireError(f"expected an 'execute' message, got {kind!r}")
        req = ExecuteRequest.model_validate(body)
        wp = arrays.get("waypoints")
        if (
            wp is None
            or wp.ndim != 3
            or wp.shape[1:] != (4, 4)
            or not 1 <= len(wp) <= MAX_WAYPOINTS
        ):
            raise WireError(
                f"execute needs 'waypoints' of shape (K, 4, 4), 1 <= K <= {MAX_WAYPOINTS}"
            )
        if not np.isfinite(wp).all():
            raise WireError("waypoints must be finite")
        acts = arrays.get("actuations")
        if acts is not None and (acts.shape != (len(wp), 9) or not np.isfinite(acts).all()):
            raise WireError(
                f"actuations must be finite, of shape (K, 9) with K = {len(wp)} like the"
                f" waypoints; got {acts.shape}"
            )
        guard = None
        if req.guard is not None:
            states = arrays.get("grid_states")
            if states is None or states.ndim != 3 or states.dtype != np.uint8:
                raise WireError("a guard needs 'grid_states', a 3-D uint8 array")
            guard = MotionGuard.build(req.guard, states, DEFAULT_ARM)
        arm = ZenohArm(self.session, req.arm_id, owner=req.owner)
        watch: OwnerWatch | None = None
        try:
            executor = Executor(arm, self.policy, req.config, guard=guard)
            with self._lock:
                if req.arm_id in self._running:
                    raise BackendError(f"arm {req.arm_id} is already executing a path")
                self._running[req.arm_id] = executor

            def progress(w: WaypointResult) -> None:
                if watch is None or not watch.lost:  # nobody to report to once it is gone
                    body = {"arm_id": req.arm_id, **_summary(w)}
                    self._progress.put(pack("waypoint_progress", body))

            logs.event(
                log,
                "execution.started",
                arm=req.arm_id,
                waypoints=len(wp),
                feedforward=acts is not None,
                guarded=guard is not None,
                owner=req.owner,
            )
            t0 = time.monotonic()
            try:
                if req.owner is not None:  # its token drops: stop now, send no more motion
                    what = f"the execution on arm {req.arm_id}"
                    owner = req.owner
                    watch = OwnerWatch(
                        self.session, owner, lambda: _abort(arm, executor, owner), what
                    )
                result: ExecutionResult = executor.run(
                    list(wp), on_waypoint=progress, actuations=acts
                )
            except HyReachError as exc:
                if watch is not None and watch.lost:
                    raise BackendError(
                        f"execution on arm {req.arm_id} aborted: its owner {req.owner} went away"
                    ) from exc
                raise
            finally:
                if watch is not None:
                    watch.close()
                with self._lock:
                    self._running.pop(req.arm_id, None)
        finally:
            arm.close()
        total = time.monotonic() - t0
        timings = {f"arm.{verb}": round(s, 4) for verb, s in arm.seconds.items()}
        # the rest: the policy, the guard's checks, packing
        timings["control"] = round(max(0.0, total - sum(arm.seconds.values())), 4)
        reply: dict[str, object] = {
            "reached": result.reached,
            "stopped": result.stopped,
            "steps": result.steps,
            "waypoints": [_summary(w) for w in result.waypoints],
            "timings": timings,
        }
        if watch is not None and watch.lost:
            reply["aborted"] = f"its owner {req.owner} went away"
        logs.event(
            log,
            "execution.ended",
            logging.WARNING if "aborted" in reply else logging.INFO,
            arm=req.arm_id,
            reached=result.reached,
            stopped=result.stopped,
            steps=result.steps,
            duration_s=round(time.monotonic() - t0, 3),
            aborted=reply.get("aborted"),
        )
        return pack("execution_result", reply)

    def stop(self, data: bytes) -> bytes:
        _, body, _ = unpack(data)
        arm_id = str(body.get("arm_id", ""))
        with self._lock:
            executor = self._running.get(arm_id)
        if executor is not None:
            executor.stop()
        logs.event(log, "execution.stop", arm=arm_id, was_running=executor is not None)
        return pack("stopped", {"arm_id": arm_id, "was_running": executor is not None})


def _abort(arm: ZenohArm, executor: Executor, owner: str) -> None:
    """The owner went away: send no more motion, halt the execution at once and stop the arm
    until the motion in flight has answered (at most `ABORT_SETTLE_S`)."""
    logs.event(
        log,
        "execution.aborted",
        logging.WARNING,
        arm=arm.arm_id,
        owner=owner,
        job_id=job_of(owner),
        why="its owner token dropped",
    )
    arm.refuse_motion(f"its owner {owner} went away")
    executor.stop()  # the executor ends at its next control step; the arm stops now
    deadline = time.monotonic() + ABORT_SETTLE_S
    while arm.in_motion and time.monotonic() < deadline:
        time.sleep(0.05)
        with contextlib.suppress(HyReachError):
            arm.stop()  # a motion that reached the node after the first stop


def serve(
    session: zenoh.Session, worker_id: str, policy: Pose2ActPolicy | None = None
) -> WorkerNode:
    """Serve the control verbs as worker `worker_id`."""
    s = ControlService(session, worker_id, policy)
    return WorkerNode(session, KIND, worker_id, {"execute": s.execute, "stop": s.stop})
