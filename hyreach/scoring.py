"""The evaluation's scoring facts and rules (the paper's metrics, DESIGN.md "Metrics").

A `TruthSnapshot` holds what the simulator's truth says at one instant about one goal object;
`sr_2cm` and `sr_touch` turn it into the paper's success flags. These are evaluation-only
values: nothing that decides how the robot moves may read them."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

SR_DISTANCE_M = 0.02  # m: SR@2cm, true tip to the goal object's surface
VISIBLE_MIN_PIXELS = 50  # goal pixels in the truth segmentation of the tip camera (of 320x240)
CLOSE_RANGE_M = 0.01  # m: a camera this close to the goal's surface sees it when it faces it


class ContactTally(BaseModel):
    """Contacts observed while the arm moved, since the last reset. One motion is one
    `actuate` call (its settle steps are sampled); a contact is penetration or touching
    (PyBullet contact distance <= 0) between an arm link and a scene object, or, for the
    `self_*` counts, between two of the arm's own links that only a self-collision brings
    together (`sim_backend.pybullet.contact_tally.SelfPairs` says which pairs count)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    motions: int = Field(0, ge=0, description="actuate calls since the reset")
    samples: int = Field(0, ge=0, description="physics steps sampled for contacts")
    rigid_motions: int = Field(0, ge=0, description="motions in which a rigid link touched")
    soft_motions: int = Field(0, ge=0, description="motions in which the soft segment touched")
    rigid_samples: int = Field(0, ge=0, description="samples with a rigid-link contact")
    soft_samples: int = Field(0, ge=0, description="samples with a soft-segment contact")
    max_soft_links: int = Field(0, ge=0, description="most soft links in contact at once")
    rigid_objects: tuple[str, ...] = ()
    rigid_parts: tuple[str, ...] = Field(
        (), description='which rigid link touched which object ("link_6:crate")'
    )
    soft_objects: tuple[str, ...] = ()
    self_motions: int = Field(0, ge=0, description="motions in which the arm touched itself")
    self_samples: int = Field(0, ge=0, description="samples with a self-contact")
    self_pairs: tuple[str, ...] = Field(
        (), description='the link pairs seen touching ("link_3-soft_7")'
    )


class TruthSnapshot(BaseModel):
    """The scoring facts about goal object `goal` at one instant (world frame, metres)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    goal: str
    tip_position_m: tuple[float, float, float] = Field(description="true tip position")
    tip_z: tuple[float, float, float] = Field(description="true tip tangent (camera axis)")
    goal_centre_m: tuple[float, float, float]
    centre_distance_m: float = Field(ge=0, description="true tip to the goal's centre")
    surface_distance_m: float = Field(
        description="true tip to the goal's surface (PyBullet closest points; < 0 inside)"
    )
    visible_pixels: int = Field(ge=0, description="goal pixels in a truth render of the tip view")
    camera_surface_distance_m: float = Field(
        description="true camera centre to the goal's surface (< 0: the camera is inside it)"
    )
    goal_ahead: bool = Field(description="the goal's centre is inside the camera's view cone")
    tip_contact: bool = Field(description="the tip link touches the goal (within 2 mm)")
    rigid_now: tuple[str, ...] = Field((), description="objects rigid links touch right now")
    soft_now: tuple[str, ...] = Field((), description="objects soft links touch right now")
    self_now: tuple[str, ...] = Field((), description="own link pairs touching right now")
    tally: ContactTally = Field(default_factory=ContactTally)

    @property
    def visible(self) -> bool:
        """At least `VISIBLE_MIN_PIXELS` unoccluded goal pixels in the truth render (near plane
        1 mm); or, at close range (the camera within `CLOSE_RANGE_M` of the surface, or inside
        it, where no render can show it), the goal's centre ahead of the camera."""
        if self.camera_surface_distance_m < CLOSE_RANGE_M:
            return self.goal_ahead or self.visible_pixels >= VISIBLE_MIN_PIXELS
        return self.visible_pixels >= VISIBLE_MIN_PIXELS


def sr_2cm(s: TruthSnapshot) -> bool:
    """SR@2cm: the tip within 2 cm of the goal's surface and the goal visible in the tip
    camera (`TruthSnapshot.visible`)."""
    return s.surface_distance_m <= SR_DISTANCE_M and s.visible


def sr_touch(s: TruthSnapshot) -> bool:
    """SR@Touch: the tip in contact with the goal object."""
    return s.tip_contact
