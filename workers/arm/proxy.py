"""`ZenohArm`: the `ArmBackend` protocol implemented over zenoh, talking to an arm node."""

from __future__ import annotations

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
        self, session: zenoh.Session, arm_id: str, arm: ArmDescription | None = None
    ) -> None:
        self.arm = arm or ArmDescription()
        self.arm_id = arm_id
        self._client = WorkerClient(session, KIND)
        self._closed = False

    def _call(self, verb: str, payload: bytes, timeout: float = QUERY_TIMEOUT) -> bytes:
        if self._closed:
            raise BackendError("this ZenohArm is closed; create a new one")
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

    def describe(self) -> BackendInfo:
        return unpack_info(self._call("describe", pack("describe", {})))

    def reset(self, scene: SceneRef, seed: int = 0) -> TipPose:
        ref: object = scene.model_dump(mode="json") if isinstance(scene, Scene) else str(scene)
        if isinstance(scene, Path):
            ref = str(scene)
        return unpack_pose(
            self._call("reset", pack("reset", {"scene": ref, "seed": int(seed)}), MOTION_TIMEOUT)
        )

    def actuate(self, u: Array) -> ActuationReport:
        arr = validate_actuation(u)  # malformed commands never leave this process
        return unpack_report(
            self._call("actuate", pack("actuate", {}, {"u": np.asarray(arr)}), MOTION_TIMEOUT)
        )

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

    def close(self) -> None:
        if not self._closed:
            self._client.close()
        self._closed = True

    def __enter__(self) -> ZenohArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
