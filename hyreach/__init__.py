"""HyReach kernel: arm description, kinematics, CC soft model, backbone sampling, scene schema.

Pure computation, no I/O.
"""

from hyreach.actuation import ACTUATION_NAMES, ClipResult, clip_actuation, validate_actuation
from hyreach.arm_description import (
    DEFAULT_ARM,
    N_ACTUATIONS,
    N_CHAMBERS,
    N_JOINTS,
    ArmDescription,
    BackboneSpec,
    CameraSpec,
    RigidArmSpec,
    SensorSpec,
    SoftSegmentSpec,
)
from hyreach.backbone import Backbone, backbone_points, rigid_polyline, soft_frames, tip_pose
from hyreach.cc_model import cc_to_pressures, cc_transform, pressures_to_cc
from hyreach.errors import (
    BackendError,
    CalibrationError,
    ConfigError,
    HyReachError,
    LimitError,
    NotSupportedError,
    SceneError,
)
from hyreach.rigid_fk import rigid_fk

__all__ = [
    "ACTUATION_NAMES",
    "DEFAULT_ARM",
    "N_ACTUATIONS",
    "N_CHAMBERS",
    "N_JOINTS",
    "ArmDescription",
    "Backbone",
    "BackboneSpec",
    "BackendError",
    "CalibrationError",
    "CameraSpec",
    "ClipResult",
    "ConfigError",
    "HyReachError",
    "LimitError",
    "NotSupportedError",
    "RigidArmSpec",
    "SceneError",
    "SensorSpec",
    "SoftSegmentSpec",
    "backbone_points",
    "cc_to_pressures",
    "cc_transform",
    "clip_actuation",
    "pressures_to_cc",
    "rigid_fk",
    "rigid_polyline",
    "soft_frames",
    "tip_pose",
    "validate_actuation",
]
