"""Serving an `ArmBackend` on zenoh: one verb per backend method (see docs/ZENOH.md).

Verbs run on zenoh's callback threads, so `stop` is answered while an `actuate` is still
settling; one motion at a time per arm (a second `actuate` or `reset` during a motion is
refused with a clear error rather than queued)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import zenoh

from hyreach.errors import BackendError
from hyreach.scene.schema import Scene
from hyreach.wire import WireError, pack
from sim_backend.protocol import ArmBackend
from workers.arm.messages import (
    KIND,
    expect,
    pack_info,
    pack_joints,
    pack_pose,
    pack_report,
    pack_view,
)
from workers.runtime.node import WorkerNode


class ArmService:
    """The verb handlers around one backend (independent of zenoh)."""

    def __init__(self, backend: ArmBackend) -> None:
        self.backend = backend
        self._motion = threading.Lock()

    def _exclusive(self, what: str) -> threading.Lock:
        if not self._motion.acquire(blocking=False):
            raise BackendError(
                f"the arm is busy with another motion; {what} refused (send stop first)"
            )
        return self._motion

    def describe(self, data: bytes) -> bytes:
        return pack_info(self.backend.describe())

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
            return pack_pose(self.backend.reset(scene, seed))
        finally:
            lock.release()

    def actuate(self, data: bytes) -> bytes:
        _, arrays = expect(data, "actuate")
        u = arrays.get("u")
        if u is None:
            raise WireError("actuate needs an array 'u' of 9 actuations")
        lock = self._exclusive("actuate")
        try:
            return pack_report(self.backend.actuate(np.asarray(u, dtype=float)))
        finally:
            lock.release()

    def pose(self, data: bytes) -> bytes:
        return pack_pose(self.backend.read_pose())

    def joints(self, data: bytes) -> bytes:
        return pack_joints(self.backend.joint_state())

    def capture(self, data: bytes) -> bytes:
        return pack_view(self.backend.capture())

    def stop(self, data: bytes) -> bytes:
        self.backend.stop()
        return pack("stopped", {})


def serve_arm(session: zenoh.Session, arm_id: str, backend: ArmBackend) -> WorkerNode:
    """Serve `backend` as arm `arm_id`: verbs on hyreach/arm/<arm_id>/<verb>, liveliness token
    hyreach/workers/arm/<arm_id>."""
    s = ArmService(backend)
    handlers = {
        "describe": s.describe,
        "reset": s.reset,
        "actuate": s.actuate,
        "pose": s.pose,
        "joints": s.joints,
        "capture": s.capture,
        "stop": s.stop,
    }
    return WorkerNode(session, KIND, arm_id, handlers)
