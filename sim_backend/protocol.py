"""The `ArmBackend` protocol every arm implements (PyBullet, Rigid Only, planar, hardware, a
zenoh proxy), and the evaluation-only `SimulatorTruth` protocol that only simulators offer.

Lifecycle: construct -> `reset(scene, seed)` -> any number of `actuate`/`read_pose`/`capture`/
`joint_state` -> `close()`. `stop()` may be called from another thread at any time: the current
`actuate` returns at its next control step with `stopped=True`. Backends are context managers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

from hyreach.arm_description import ArmDescription
from hyreach.contacts import ContactReport
from hyreach.scene.schema import Scene
from hyreach.se3 import Array
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose

SceneRef = Scene | str | Path

CAP_CAPTURE = "capture"
CAP_SOFT = "soft_segment"
CAP_TRUTH = "simulator_truth"


@runtime_checkable
class ArmBackend(Protocol):
    """A hybrid arm the rest of HyReach can drive."""

    arm: ArmDescription

    def describe(self) -> BackendInfo:
        """What this backend is and can do; needs no reset or connection."""
        ...

    def reset(self, scene: SceneRef, seed: int = 0) -> TipPose:
        """Load `scene` (a `Scene`, a built-in name or a file path), randomised by `seed`, move
        the arm to the scene's home actuation, and return the settled, sensed tip pose."""
        ...

    def actuate(self, u: Array) -> ActuationReport:
        """Clip `u` (9,) to the limits, apply it, step until the arm settles (bounded) and
        report what was applied and the settled, sensed tip pose. A malformed `u` raises
        `LimitError` before anything moves."""
        ...

    def read_pose(self) -> TipPose:
        """The tip pose sensor's current reading (noisy)."""
        ...

    def capture(self) -> CameraView:
        """One RGB frame from the tip camera with the camera pose the robot can know."""
        ...

    def joint_state(self) -> JointState:
        """Measured joint state and the commanded pressures."""
        ...

    def stop(self) -> None:
        """Halt motion at the next control step (thread-safe)."""
        ...

    def close(self) -> None:
        """Release the backend; idempotent."""
        ...

    def __enter__(self) -> ArmBackend: ...

    def __exit__(self, *exc: object) -> None: ...


@runtime_checkable
class SimulatorTruth(Protocol):
    """Evaluation only: what the simulator knows and the robot does not. Used for scoring and
    for data-collection labels, never by perception, planning or control."""

    def true_tip_pose(self) -> Array:
        """Noise-free T_world_tip (4, 4)."""
        ...

    def contacts(self) -> ContactReport:
        """Current contacts between the arm and the scene."""
        ...

    def goal_positions(self) -> dict[str, Array]:
        """Centre (3,) m of every goal object in the current scene instance, by name."""
        ...
