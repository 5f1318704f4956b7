"""What an arm backend reports: sensed tip poses, actuation reports, camera views, joint state.

All poses are 4x4 homogeneous transforms in the world frame (metres); times are seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hyreach.se3 import Array


@dataclass(frozen=True)
class TipPose:
    """The tip pose as the robot senses it: `T_world_tip` (4, 4); z is the tip tangent."""

    T_world_tip: Array
    stamp: float

    @property
    def position(self) -> Array:
        """(3,) metres."""
        return self.T_world_tip[:3, 3]


@dataclass(frozen=True)
class JointState:
    """Measured joint angles (6,) rad, joint velocities (6,) rad/s and the chamber pressures
    (3,) kPa last commanded to the regulators."""

    positions: Array
    velocities: Array
    pressures: Array


@dataclass(frozen=True)
class ActuationReport:
    """Result of one `actuate` call. `requested` and `applied` are (9,) actuations (rad, kPa);
    `clipped` (9,) bool says which entries the limits changed. `settled` is False when the arm
    still moved after `steps` physics steps (the step budget ran out) or was stopped."""

    requested: Array
    applied: Array
    clipped: Array
    pose: TipPose
    settled: bool
    steps: int
    sim_time: float
    stopped: bool = False

    @property
    def any_clipped(self) -> bool:
        return bool(np.any(self.clipped))


@dataclass(frozen=True)
class CameraView:
    """One tip-camera frame: `rgb` (H, W, 3) uint8, the camera pose the robot can know
    `T_world_cam` (4, 4) in the OpenCV convention (x right, y down, z forward), derived from its
    own tip pose sensor, and the intrinsics `K` (3, 3) in pixels."""

    rgb: Array
    T_world_cam: Array
    K: Array
    stamp: float


@dataclass(frozen=True)
class BackendInfo:
    """A description of a backend that needs no connection: its kind, what it can do, its
    actuation limits (9,) and a free-form note."""

    kind: str
    capabilities: frozenset[str]
    lower: Array
    upper: Array
    note: str = ""
    extra: dict[str, str] = field(default_factory=dict)
