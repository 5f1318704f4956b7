"""Settings of the planar pymunk backend (pure pydantic: importable without pymunk).

The planar arm is the UR5e with its out-of-plane joints held fixed: shoulder_pan at `pi` faces
the arm towards world +x, and wrist_2 at -pi/2 keeps the flange axis (the soft segment's base
tangent) in the vertical plane of the three parallel joints shoulder_lift, elbow, wrist_1 for
any of their values. UR5e's wrist offset d4 puts that plane at world y = 0.1333 m. wrist_3 at
-pi/2 turns chamber 1 into the plane: with the segment pointing along +x, chamber 1 is on top.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hyreach.arm_description import ArmDescription

PAN_INDEX, WRIST_2_INDEX, WRIST_3_INDEX = 0, 4, 5
PLANAR_JOINTS = (1, 2, 3)  # shoulder_lift, elbow, wrist_1: indices into the 9 actuations


class PlanarConfig(BaseModel):
    """The planar backend: the three parallel joints plus in-plane bending of the soft segment.

    The soft segment is `n_links` dynamic links of `link_mass` kg each and an end cap of
    `tip_mass` kg, joined by pivots with torsional springs of `joint_stiffness` (so the bending
    stiffness is EI = joint_stiffness * length / n_links, N m^2) and `joint_damping`; each body
    also has a rotary damper of `sway_damping` to the wrist, which damps the whole-segment sway
    that pymunk's per-joint damping cannot reach. The chambers' net bending moment is
    `chamber_moment_gain` N m per kPa of the in-plane net pressure: the default bends the
    weightless segment by pi rad at one chamber's full pressure, like the CC calibration.
    The default calm window, 100 steps of 1 ms, is the PyBullet backend's 0.1 s.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    type: Literal["planar"] = "planar"
    arm: ArmDescription = Field(default_factory=ArmDescription)
    time_step: float = Field(default=1 / 1000, gt=0, le=0.005, description="s")
    settle_velocity: float = Field(default=0.02, gt=0, description="rad/s, every joint below this")
    settle_steps: int = Field(default=100, ge=1, description="calm steps in a row: settled")
    max_steps: int = Field(default=4000, ge=10, description="step budget per actuate call")
    n_links: int = Field(default=12, ge=10, le=60, description="soft links")
    link_mass: float = Field(default=0.0065, gt=0, description="per soft link, kg")
    tip_mass: float = Field(default=0.012, ge=0, description="camera + sensor at the tip, kg")
    joint_stiffness: float = Field(default=1.8, gt=0, description="per soft joint, N m / rad")
    joint_damping: float = Field(default=0.005, ge=0, description="per soft joint, N m s / rad")
    sway_damping: float = Field(default=3e-3, ge=0, description="soft body to wrist, N m s/rad")
    chamber_moment_gain: float = Field(default=0.0047, gt=0, description="N m per kPa")
    gravity: float = Field(default=9.81, ge=0, description="m/s^2, along world -z")
    friction: float = Field(default=0.6, ge=0, description="soft segment against obstacles")
    solver_iterations: int = Field(default=10, ge=1, le=100)
    ground: bool = Field(default=False, description="add a static floor named 'ground' at z = 0")
    shoulder_pan: float = Field(default=math.pi, description="fixed, rad; pi faces world +x")
    wrist_2: float = Field(default=-math.pi / 2, description="fixed, rad; must be +-pi/2")
    wrist_3: float = Field(default=-math.pi / 2, description="fixed, rad; turns the chambers")
    sensor_seed: int | None = Field(default=None, description="noise seed; None: the reset seed")

    @model_validator(mode="after")
    def _planar(self) -> PlanarConfig:
        if abs(abs(math.sin(self.wrist_2)) - 1.0) > 1e-9:
            raise ValueError(
                f"wrist_2 must be +-pi/2 so the flange axis stays in the arm's plane, "
                f"got {self.wrist_2}"
            )
        joints = self.arm.rigid.joints
        for name, idx in (("shoulder_pan", PAN_INDEX), ("wrist_2", WRIST_2_INDEX),
                          ("wrist_3", WRIST_3_INDEX)):  # fmt: skip
            value, j = getattr(self, name), joints[idx]
            if not j.lower <= value <= j.upper:
                raise ValueError(f"{name} = {value} is outside its limits {j.lower}..{j.upper}")
        return self
