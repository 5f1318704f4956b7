"""The control worker: executes tip-pose waypoints on an arm over zenoh with the learned
controller, publishing progress per waypoint.

Verbs on `hyreach/control/<id>/<verb>` (token `hyreach/workers/control/<id>`):
- `execute`: body {arm_id, config (ExecutorConfig)}, array waypoints (K, 4, 4) world T_world_tip,
  optional array actuations (K, 9) (rad, kPa: the planner's configurations of the waypoints, fed
  forward; see `workers.control.executor`) -> `execution_result` {reached, stopped, steps,
  waypoints: [{index, reached, steps, position_error_m, orientation_error_deg}]}; one execution
  at a time per arm.
- `stop`: body {arm_id} -> halts that execution at its next control step (and the arm's motion).
Progress: a `waypoint_progress` frame put on `hyreach/control/<id>/progress` after each
waypoint. The arm is reached only through `ZenohArm`: the worker never imports the simulator.
"""

from __future__ import annotations

import threading

import numpy as np
import zenoh
from pydantic import BaseModel, ConfigDict, Field

from hyreach.errors import BackendError
from hyreach.wire import WireError, pack, unpack
from workers.arm.proxy import ZenohArm
from workers.control.executor import ExecutionResult, Executor, ExecutorConfig, WaypointResult
from workers.control.policy import Pose2ActPolicy
from workers.runtime.node import WorkerNode

KIND = "control"
MAX_WAYPOINTS = 500


class ExecuteRequest(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    arm_id: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    config: ExecutorConfig = Field(default_factory=ExecutorConfig)


def _summary(w: WaypointResult) -> dict[str, object]:
    return {
        "index": w.index,
        "reached": w.reached,
        "steps": w.steps,
        "position_error_m": w.position_error_m,
        "orientation_error_deg": w.orientation_error_deg,
        "advanced_m": w.advanced_m,
        "contact": w.contact,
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
        arm = ZenohArm(self.session, req.arm_id)
        try:
            executor = Executor(arm, self.policy, req.config)
            with self._lock:
                if req.arm_id in self._running:
                    raise BackendError(f"arm {req.arm_id} is already executing a path")
                self._running[req.arm_id] = executor

            def progress(w: WaypointResult) -> None:
                self._progress.put(pack("waypoint_progress", {"arm_id": req.arm_id, **_summary(w)}))

            try:
                result: ExecutionResult = executor.run(
                    list(wp), on_waypoint=progress, actuations=acts
                )
            finally:
                with self._lock:
                    self._running.pop(req.arm_id, None)
        finally:
            arm.close()
        return pack(
            "execution_result",
            {
                "reached": result.reached,
                "stopped": result.stopped,
                "steps": result.steps,
                "waypoints": [_summary(w) for w in result.waypoints],
            },
        )

    def stop(self, data: bytes) -> bytes:
        _, body, _ = unpack(data)
        arm_id = str(body.get("arm_id", ""))
        with self._lock:
            executor = self._running.get(arm_id)
        if executor is not None:
            executor.stop()
        return pack("stopped", {"arm_id": arm_id, "was_running": executor is not None})


def serve(
    session: zenoh.Session, worker_id: str, policy: Pose2ActPolicy | None = None
) -> WorkerNode:
    """Serve the control verbs as worker `worker_id`."""
    s = ControlService(session, worker_id, policy)
    return WorkerNode(session, KIND, worker_id, {"execute": s.execute, "stop": s.stop})
