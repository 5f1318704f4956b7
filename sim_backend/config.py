"""Configurations of the PyBullet backends (the hybrid arm and its Rigid Only variant)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import ArmDescription


class SoftPhysics(BaseModel):
    """The simulated soft segment's physics (the "hardware", unknown to the robot's CC model).

    The segment is `n_links` short links joined by revolute joints whose axes alternate between
    the link's x and y axes. Each joint has a stiffening torsional spring,
    tau = -k (q + stiffening q^3), viscous damping (applied implicitly, as a zero-velocity motor
    whose force bound is damping * |qdot|), and the bending moment of the chambers,
    M = chamber_offset * chamber_area * sum_i p_i (u_i x z), uniform along the segment. Gravity
    and contacts act on the links as on any body. The links' rotational inertia is multiplied by
    `inertia_scale` so that the explicit spring stays stable at a 1 ms step; this slows the
    oscillations, not where the segment comes to rest.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    n_links: int = Field(12, ge=10, le=60)
    mass: float = Field(0.08, gt=0, description="whole segment, kg")
    tip_mass: float = Field(0.012, ge=0, description="camera + sensor at the tip, kg")
    stiffness: float = Field(1.5, gt=0, description="per joint, N m / rad")
    stiffening: float = Field(0.6, ge=0, description="cubic stiffening, 1/rad^2")
    damping: float = Field(0.06, ge=0, description="per joint, N m s / rad")
    chamber_offset: float = Field(0.011, gt=0, description="chamber centroid to backbone, m")
    chamber_area: float = Field(8.2e-4, gt=0, description="effective chamber area, m^2")
    joint_limit: float = Field(0.8, gt=0, description="per joint bending limit, rad")
    inertia_scale: float = Field(
        5.0, ge=1, description="rotational inertia multiplier of the soft links (numerical)"
    )


class PyBulletConfig(BaseModel):
    """The PyBullet emulation of the hybrid arm (DIRECT mode, TinyRenderer)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    type: Literal["pybullet"] = "pybullet"
    arm: ArmDescription = Field(default_factory=ArmDescription)
    soft: SoftPhysics = Field(default_factory=SoftPhysics)
    time_step: float = Field(1 / 1000, gt=0, le=0.01, description="s")
    settle_velocity: float = Field(0.02, gt=0, description="rad/s, every joint below this")
    settle_time: float = Field(0.05, gt=0, description="s of calm needed to call it settled")
    max_time: float = Field(6.0, gt=0, description="simulated-time budget per actuate call, s")
    joint_profile: Literal["target", "min-jerk"] = Field(
        "min-jerk",
        description="how the rigid joints are driven to a command: 'min-jerk' (the default) "
        "feeds a setpoint along the straight joint-space line every physics step, as a UR "
        "controller does (no overshoot: the arm stays on the line the planner checked); "
        "'target' sets the end position, each joint's speed capped so all arrive together "
        "(the PD motors overshoot: the shoulder by 3 deg on a 4 deg move, the forearm 4 cm off "
        "the line; docs/RESULTS.md, sessions 11 and 19)",
    )
    joint_acceleration: float = Field(
        10.0,
        gt=0,
        le=100.0,
        description="rad/s^2, the rigid joints' peak acceleration under 'min-jerk' (a UR arm "
        "allows about 10-40)",
    )
    rigid_only: bool = Field(False, description="replace the soft segment by a rigid link")
    sensor_seed: int | None = Field(None, description="noise seed; None: derived from reset seed")
    capture_pose_samples: int = Field(
        16,
        ge=1,
        le=256,
        description="tracker readings averaged into a frame's camera pose (the arm is still)",
    )
    cache_dir: str | None = Field(None, description="where generated URDF/textures go")


class RigidOnlyConfig(PyBulletConfig):
    """The paper's Rigid Only baseline: the soft segment is one rigid link of equal length."""

    type: Literal["rigid-only"] = "rigid-only"  # type: ignore[assignment]
    rigid_only: bool = True
