"""`ZenohArm`: the `ArmBackend` protocol implemented over zenoh, talking to an arm node. Made
with an `owner` (an owner key, `workers.runtime.lease`), its `reset` and `actuate` carry that
lease, so they are served while the owner holds the arm (`acquire`) and refused once it is
gone; without one they are served only while nobody holds the arm."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from hyreach.actuation import validate_actuation
from hyreach.arm_description import ArmDescription
from hyreach.errors import BackendError
from hyreach.scene.schema import Scene
from hyreach.scoring import TruthSnapshot
from hyreach.se3 import Array
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from hyreach.wire import pack
from sim_backend.protocol import SceneRef
from workers.arm.messages import (
    KIND,
    TRUTH_VERB,
    expect,
    pack_acquire,
    pack_actuate,
    pack_release,
    pack_reset,
    pack_truth_request,
    unpack_info,
    unpack_joints,
    unpack_pose,
    unpack_report,
    unpack_truth,
    unpack_view,
)
from workers.runtime.client import RemoteError, WorkerClient

MOTION_TIMEOUT = 60.0  # s: longest a reset or actuate may take to answer
QUERY_TIMEOUT = 10.0


class ZenohArm:
    """A remote arm; same lifecycle and errors as a local backend."""

    def __init__(
        self,
        session: zenoh.Session,
        arm_id: str,
        arm: ArmDescription | None = None,
        owner: str | None = None,
    ) -> None:
        self.arm = arm or ArmDescription()
        self.arm_id, self.owner = arm_id, owner
        self._client = WorkerClient(session, KIND)
        self._closed = False
        self._refused: str | None = None  # why motion is no longer sent (refuse_motion)
        self._moving = 0  # motion calls in flight
        self._lock = threading.Lock()
        self.seconds: dict[str, float] = {}  # wall time spent in each verb's calls, s

    def _call(self, verb: str, payload: bytes, timeout: float = QUERY_TIMEOUT) -> bytes:
        if self._closed:
            raise BackendError("this ZenohArm is closed; create a new one")
        t0 = time.perf_counter()
        try:
            return self._client.call(verb, payload, timeout=timeout, worker_id=self.arm_id)
        except RemoteError as exc:
            # re-raise the arm node's domain errors as the same kinds a local backend raises
            from hyreach import errors

            cls = getattr(errors, exc.code, None)
            msg = str(exc).split(": ", 1)[-1]
            if isinstance(cls, type) and issubclass(cls, errors.HyReachError):
                raise cls(msg) from None
            raise BackendError(f"arm {self.arm_id}: {exc}") from None
        finally:
            with self._lock:
                self.seconds[verb] = self.seconds.get(verb, 0.0) + time.perf_counter() - t0

    def describe(self) -> BackendInfo:
        return unpack_info(self._call("describe", pack("describe", {})))

    def reset(self, scene: SceneRef, seed: int = 0) -> TipPose:
        ref: object = scene.model_dump(mode="json") if isinstance(scene, Scene) else str(scene)
        if isinstance(scene, Path):
            ref = str(scene)
        return unpack_pose(self._move("reset", pack_reset(ref, seed, self.owner)))

    def actuate(self, u: Array) -> ActuationReport:
        arr = validate_actuation(u)  # malformed commands never leave this process
        return unpack_report(self._move("actuate", pack_actuate(np.asarray(arr), self.owner)))

    def _move(self, verb: str, payload: bytes) -> bytes:
        with self._lock:
            if self._refused is not None:
                raise BackendError(f"arm {self.arm_id}: {verb} not sent: {self._refused}")
            self._moving += 1
        try:
            return self._call(verb, payload, MOTION_TIMEOUT)
        finally:
            with self._lock:
                self._moving -= 1

    def refuse_motion(self, why: str) -> None:
        """Send no more `reset` or `actuate` through this proxy (they raise `BackendError`
        with `why`); the readings and `stop` still work."""
        with self._lock:
            self._refused = why

    @property
    def in_motion(self) -> bool:
        """Whether a `reset` or `actuate` sent through this proxy has not answered yet."""
        with self._lock:
            return self._moving > 0

    def acquire(self, owner: str | None = None) -> str:
        """Hold the arm for `owner` (default: this proxy's); its token must be live. Returns
        the holder. Raises `BackendError` while another live owner holds it."""
        key = owner or self.owner
        if key is None:
            raise BackendError("acquire needs an owner key")
        return str(expect(self._call("acquire", pack_acquire(key)), "held")[0]["holder"])

    def release(self, owner: str | None = None, wait_s: float = 0.0) -> bool:
        """Give the arm back (with `wait_s`, once its motion has ended, at most that long).
        Returns whether the arm was idle when released."""
        key = owner or self.owner
        if key is None:
            raise BackendError("release needs an owner key")
        data = self._call("release", pack_release(key, wait_s), QUERY_TIMEOUT + wait_s)
        return bool(expect(data, "released")[0].get("idle", True))

    def read_pose(self) -> TipPose:
        return unpack_pose(self._call("pose", pack("pose_request", {})))

    def joint_state(self) -> JointState:
        return unpack_joints(self._call("joints", pack("joints_request", {})))

    def capture(self) -> CameraView:
        return unpack_view(self._call("capture", pack("capture_request", {})))

    def stop(self) -> None:
        self._call("stop", pack("stop", {}))

    def truth_snapshot(self, goal: str) -> TruthSnapshot:
        """Evaluation only: the simulator's scoring facts about goal object `goal` (the node
        must serve the `truth` verb, `--expose-truth`). Never for deciding motion."""
        return unpack_truth(self._call(TRUTH_VERB, pack_truth_request(goal)))

    def truth_frame(self) -> CameraView:
        """Evaluation only: the tip camera's image rendered from its true pose (no sensor
        read, so the robot's sensed poses stay as they would be without it); for pictures,
        never for deciding motion."""
        return unpack_view(self._call(TRUTH_VERB, pack_truth_request("", "frame")))

    def close(self) -> None:
        if not self._closed:
            self._client.close()
        self._closed = True

    def __enter__(self) -> ZenohArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
