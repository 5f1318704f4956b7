"""Serving an `ArmBackend` on zenoh: one verb per backend method (see docs/ZENOH.md).

Verbs run on zenoh's callback threads, so `stop` is answered while an `actuate` is still
settling (or, asked to wait, once the motion has ended); one motion at a time per arm (a
second `actuate` or `reset` during a motion is refused with a clear error rather than queued).
The arm's state (sensed tip pose and joint state) is published on hyreach/arm/<arm_id>/state
after every reset, motion and stop, and repeated every `STATE_PERIOD` seconds as a heartbeat
(without a new sensor reading)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import zenoh

from hyreach.errors import BackendError
from hyreach.scene.schema import Scene
from hyreach.state import JointState, TipPose
from hyreach.wire import WireError, pack
from sim_backend.protocol import ArmBackend
from workers.arm.messages import (
    CAP_TRUTH_VERB,
    KIND,
    TRUTH_VERB,
    expect,
    pack_info,
    pack_joints,
    pack_pose,
    pack_report,
    pack_state,
    pack_truth,
    pack_view,
    unpack_truth_request,
)
from workers.runtime.node import WorkerNode

log = logging.getLogger(__name__)
MAX_STOP_WAIT_S = 30.0  # the longest a `stop` may be asked to wait for the motion to end


class ArmService:
    """The verb handlers around one backend (independent of zenoh)."""

    def __init__(
        self,
        backend: ArmBackend,
        publish: Callable[[bytes], None] | None = None,
        expose_truth: bool = False,
    ) -> None:
        self.backend = backend
        self.expose_truth = expose_truth
        if expose_truth and not callable(
            getattr(getattr(backend, "truth", None), "snapshot", None)
        ):
            raise BackendError(
                f"--expose-truth needs a simulated backend with scoring truth; "
                f"{type(backend).__name__} has none"
            )
        self._motion = threading.Lock()
        self._publish = publish
        self._last: tuple[TipPose, JointState] | None = None

    def publish_state(self, event: str) -> None:
        """Publish the current state (no-op without a publisher; never raises)."""
        if self._publish is None:
            return
        try:
            pose, joints = self.backend.read_pose(), self.backend.joint_state()
            self._last = (pose, joints)
            self._publish(pack_state(pose, joints, event))
        except Exception as exc:  # a state publication must never break a verb
            log.warning("arm state publication failed: %s", exc)

    def publish_idle(self) -> None:
        """The periodic publication: the last state again, marked idle. It reads no sensor, so
        the tracker's readings (and a simulator's noise draws) stay the verbs' own."""
        if self._publish is None or self._last is None:
            return
        try:
            self._publish(pack_state(*self._last, "idle"))
        except Exception as exc:
            log.warning("arm state publication failed: %s", exc)

    def _exclusive(self, what: str) -> threading.Lock:
        if not self._motion.acquire(blocking=False):
            raise BackendError(
                f"the arm is busy with another motion; {what} refused (send stop first)"
            )
        return self._motion

    def describe(self, data: bytes) -> bytes:
        info = self.backend.describe()
        if self.expose_truth:
            info = replace(info, capabilities=info.capabilities | {CAP_TRUTH_VERB})
        return pack_info(info)

    def reset(self, data: bytes) -> bytes:
        body, _ = expect(data, "reset")
        seed = int(body.get("seed", 0))
        ref = body.get("scene")
        scene: Scene | str | Path
        if isinstance(ref, dict):
            scene = Scene.model_validate(ref)
        elif isinstance(ref, str):
            scene = ref
        else:
            raise WireError("reset needs 'scene': a built-in name, a path, or a scene object")
        lock = self._exclusive("reset")
        try:
            out = pack_pose(self.backend.reset(scene, seed))
            self.publish_state("reset")
            return out
        finally:
            lock.release()

    def actuate(self, data: bytes) -> bytes:
        _, arrays = expect(data, "actuate")
        u = arrays.get("u")
        if u is None:
            raise WireError("actuate needs an array 'u' of 9 actuations")
        lock = self._exclusive("actuate")
        try:
            report = self.backend.actuate(np.asarray(u, dtype=float))
            self.publish_state("stopped" if report.stopped else "moved")
            return pack_report(report)
        finally:
            lock.release()

    def pose(self, data: bytes) -> bytes:
        return pack_pose(self.backend.read_pose())

    def joints(self, data: bytes) -> bytes:
        return pack_joints(self.backend.joint_state())

    def capture(self, data: bytes) -> bytes:
        return pack_view(self.backend.capture())

    def stop(self, data: bytes) -> bytes:
        """Halt the motion in progress. With `wait_s` > 0 in the request, answer only once no
        motion is in progress (halting any begun meanwhile) or `wait_s` has passed; the reply's
        `idle` says which (a caller hands the arm on only after `idle`)."""
        self.backend.stop()  # first: a stop is never refused
        try:
            body = expect(data, "stop")[0] if data else {}
            wait = min(max(float(body.get("wait_s", 0.0)), 0.0), MAX_STOP_WAIT_S)
        except (WireError, TypeError, ValueError):
            wait = 0.0
        if wait == 0.0:
            return pack("stopped", {})
        deadline = time.monotonic() + wait
        while not self._motion.acquire(timeout=0.05):
            if time.monotonic() >= deadline:
                return pack("stopped", {"idle": False})
            self.backend.stop()  # a motion begun after the first stop
        self._motion.release()
        return pack("stopped", {"idle": True})

    def truth(self, data: bytes) -> bytes:
        """Evaluation only: the scoring facts about a goal object (simulator truth)."""
        goal = unpack_truth_request(data)
        truth = getattr(self.backend, "truth", None)
        if truth is None:
            raise BackendError("no simulator truth yet: reset the arm into a scene first")
        return pack_truth(truth.snapshot(goal))


STATE_PERIOD = 1.0  # s between idle state publications


def state_key(arm_id: str) -> str:
    return f"hyreach/{KIND}/{arm_id}/state"


class ArmNode(WorkerNode):
    """A worker node that also publishes the arm's state periodically until closed."""

    def __init__(
        self,
        session: zenoh.Session,
        arm_id: str,
        service: ArmService,
        handlers: dict,
        period: float,
    ) -> None:
        super().__init__(session, KIND, arm_id, handlers)
        self._service = service
        self._halt = threading.Event()
        self._ticker = threading.Thread(target=self._tick, args=(period,), daemon=True)
        self._ticker.start()

    def _tick(self, period: float) -> None:
        while not self._halt.wait(period):
            self._service.publish_idle()

    def close(self) -> None:
        self._halt.set()
        super().close()


def serve_arm(
    session: zenoh.Session,
    arm_id: str,
    backend: ArmBackend,
    period: float = STATE_PERIOD,
    expose_truth: bool = False,
) -> WorkerNode:
    """Serve `backend` as arm `arm_id`: verbs on hyreach/arm/<arm_id>/<verb>, liveliness token
    hyreach/workers/arm/<arm_id>, state publications on hyreach/arm/<arm_id>/state. With
    `expose_truth` (evaluation only, simulated backends) the extra verb `truth` is served too;
    it never is by default."""
    publisher = session.declare_publisher(state_key(arm_id))
    s = ArmService(backend, lambda data: publisher.put(data), expose_truth)
    handlers = {
        "describe": s.describe,
        "reset": s.reset,
        "actuate": s.actuate,
        "pose": s.pose,
        "joints": s.joints,
        "capture": s.capture,
        "stop": s.stop,
    }
    if expose_truth:
        handlers[TRUTH_VERB] = s.truth
    return ArmNode(session, arm_id, s, handlers, period)
