"""The hybrid arm's description: a UR5e-class rigid arm (standard DH), the B3 soft segment,
the tip camera and the tip pose sensor, as validated pydantic settings.

Frames: the world frame has z up with the arm base on the table at the origin. DH frame i
(i = 0..6) follows the standard Denavit-Hartenberg convention; frame 6 is the tool flange.
The soft segment's base frame sits `mount_length` metres along the flange z axis; its z axis is
the soft backbone's tangent at the base. Actuations are 9 numbers: 6 joint angles (rad) then 3
chamber pressures (kPa).
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hyreach.se3 import Array

N_JOINTS = 6
N_CHAMBERS = 3
N_ACTUATIONS = N_JOINTS + N_CHAMBERS

Positive = Annotated[float, Field(gt=0)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class DHJoint(_Frozen):
    """One revolute joint in standard DH form; lengths in metres, angles in radians."""

    d: float
    a: float
    alpha: float
    lower: float = Field(ge=-2 * math.pi - 1e-9)
    upper: float = Field(le=2 * math.pi + 1e-9)
    max_velocity: Positive = Field(description="rad/s")
    max_effort: Positive = Field(description="N m")

    @model_validator(mode="after")
    def _ordered(self) -> DHJoint:
        if not self.lower < self.upper:
            raise ValueError(
                f"joint limits must satisfy lower < upper, got {self.lower}..{self.upper}"
            )
        return self


def _ur5e_joints() -> tuple[DHJoint, ...]:
    # Universal Robots' published DH parameters for the UR5e. The elbow is limited to +-pi
    # (as UR's own software does) because the forearm would otherwise pass through the upper arm.
    two_pi, pi, v = 2 * math.pi, math.pi, math.pi  # 180 deg/s on every UR5e joint
    return (
        DHJoint(
            d=0.1625,
            a=0.0,
            alpha=pi / 2,
            lower=-two_pi,
            upper=two_pi,
            max_velocity=v,
            max_effort=150,
        ),
        DHJoint(
            d=0.0, a=-0.425, alpha=0.0, lower=-two_pi, upper=two_pi, max_velocity=v, max_effort=150
        ),
        DHJoint(d=0.0, a=-0.3922, alpha=0.0, lower=-pi, upper=pi, max_velocity=v, max_effort=150),
        DHJoint(
            d=0.1333,
            a=0.0,
            alpha=pi / 2,
            lower=-two_pi,
            upper=two_pi,
            max_velocity=v,
            max_effort=28,
        ),
        DHJoint(
            d=0.0997,
            a=0.0,
            alpha=-pi / 2,
            lower=-two_pi,
            upper=two_pi,
            max_velocity=v,
            max_effort=28,
        ),
        DHJoint(
            d=0.0996, a=0.0, alpha=0.0, lower=-two_pi, upper=two_pi, max_velocity=v, max_effort=28
        ),
    )


class RigidArmSpec(_Frozen):
    """The 6-DoF rigid arm. `link_radii` (m) are the capsule radii of the 7 backbone segments
    base->1, 1->2, ..., 5->6, flange->soft base (the mount)."""

    name: str = "ur5e"
    joints: tuple[DHJoint, ...] = Field(default_factory=_ur5e_joints)
    link_radii: tuple[float, ...] = (0.075, 0.06, 0.05, 0.045, 0.045, 0.045, 0.035)
    mount_length: Positive = Field(0.04, description="flange to soft-segment base, m")

    @model_validator(mode="after")
    def _shapes(self) -> RigidArmSpec:
        if len(self.joints) != N_JOINTS:
            raise ValueError(
                f"joints must list exactly {N_JOINTS} DH joints, got {len(self.joints)}"
            )
        if len(self.link_radii) != N_JOINTS + 1 or min(self.link_radii) <= 0:
            raise ValueError(f"link_radii must hold {N_JOINTS + 1} positive radii")
        return self


class SoftSegmentSpec(_Frozen):
    """The B3 soft segment: three chambers `chamber_angles_deg` apart around the backbone,
    pressures 0..`pressure_max` kPa. Its pressure -> curvature map is the polynomial
    kappa = sum_k curvature_coeffs[k] * m**(k+1) (1/m), where m = |sum_i p_i u_i| / pressure_max
    is the dimensionless net bending pressure (u_i: unit vector towards chamber i). The default
    coefficients come from `hyreach sim calibrate` against the simulated segment."""

    length: Positive = Field(0.20, description="m")
    radius: Positive = Field(0.02, description="m")
    chamber_angles_deg: tuple[float, float, float] = (0.0, 120.0, 240.0)
    pressure_max: Positive = Field(100.0, description="kPa")
    # fitted by `hyreach sim calibrate` (5-level grid, hanging pose); see docs/BENCHMARKS.md
    curvature_coeffs: tuple[float, ...] = (16.06, 0.64, -0.93)

    @model_validator(mode="after")
    def _coeffs(self) -> SoftSegmentSpec:
        if not self.curvature_coeffs:
            raise ValueError("curvature_coeffs must hold at least one coefficient")
        return self

    @cached_property
    def chamber_dirs(self) -> Array:
        """Unit vectors (3, 2) from the backbone towards each chamber, in the soft base frame."""
        a = np.deg2rad(np.asarray(self.chamber_angles_deg))
        return np.stack([np.cos(a), np.sin(a)], axis=1)


class CameraSpec(_Frozen):
    """Pinhole tip camera looking along the tip tangent (OpenCV frame: x right, y down,
    z forward). `hfov_deg` is the horizontal field of view; pixels are square."""

    width: int = Field(320, gt=0)
    height: int = Field(240, gt=0)
    hfov_deg: float = Field(68.0, gt=10, lt=170)
    near: Positive = 0.01
    far: Positive = 3.0
    forward_offset: float = Field(0.005, description="camera centre ahead of the tip, m")

    @property
    def fx(self) -> float:
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2 * math.atan((self.height / 2) / self.fx))

    @property
    def K(self) -> Array:
        """Intrinsic matrix (3, 3) in pixels."""
        f = self.fx
        return np.array([[f, 0.0, self.width / 2], [0.0, f, self.height / 2], [0.0, 0.0, 1.0]])


class SensorSpec(_Frozen):
    """The tip pose sensor (electromagnetic tracker): isotropic Gaussian noise."""

    position_noise_m: float = Field(0.001, ge=0)
    orientation_noise_deg: float = Field(0.5, ge=0)


class BackboneSpec(_Frozen):
    """Backbone sampling for collision checks: `n_points` in all, `n_soft` of them on the soft
    segment (ending at the tip) and the rest spread uniformly over the rigid links. The soft part
    gets a dense share so that a contact budget tau of 10-15 points (the paper's lax setting) is
    meaningful."""

    n_points: int = Field(50, ge=4)
    n_soft: int = Field(25, ge=2)

    @model_validator(mode="after")
    def _split(self) -> BackboneSpec:
        if not 2 <= self.n_soft <= self.n_points - 2:
            raise ValueError(
                f"n_soft must be in 2..n_points-2, got {self.n_soft} of {self.n_points}"
            )
        return self

    @property
    def n_rigid(self) -> int:
        return self.n_points - self.n_soft


class ArmDescription(_Frozen):
    """Everything the robot knows about itself."""

    rigid: RigidArmSpec = Field(default_factory=RigidArmSpec)
    soft: SoftSegmentSpec = Field(default_factory=SoftSegmentSpec)
    camera: CameraSpec = Field(default_factory=CameraSpec)
    sensor: SensorSpec = Field(default_factory=SensorSpec)
    backbone: BackboneSpec = Field(default_factory=BackboneSpec)

    @property
    def actuation_lower(self) -> Array:
        """Lower limits (9,): rad for joints, kPa for pressures."""
        return np.array([j.lower for j in self.rigid.joints] + [0.0] * N_CHAMBERS)

    @property
    def actuation_upper(self) -> Array:
        """Upper limits (9,)."""
        return np.array(
            [j.upper for j in self.rigid.joints] + [self.soft.pressure_max] * N_CHAMBERS
        )

    @property
    def dh(self) -> Array:
        """DH table (6, 3) with columns d, a, alpha."""
        return np.array([[j.d, j.a, j.alpha] for j in self.rigid.joints])


DEFAULT_ARM = ArmDescription()
