"""The arm's plane and the in-plane kinematics of the UR5e, derived from hyreach's DH model.

With shoulder_pan, wrist_2 (+-pi/2) and wrist_3 fixed, joints 2, 3 and 4 rotate about one world
direction `n` (the plane normal) and every frame from DH frame 4 on, the flange and the soft
segment lie in the plane {p : n . p = offset}. 2D coordinates are (h . p, z) with h = n x z_world,
so the 2D y axis is world up and gravity is 2D -y; for shoulder_pan = pi, n = +y, h = +x and the
2D plane is world (x, z). A joint rotation by q about +n is the 2D rotation by -q.

Every rigid link is a body whose local 2D coordinates are its world 2D offsets at the reference
configuration q_ref = (pan, 0, 0, 0, wrist_2, wrist_3) from the body's pivot, so at joint values
q its 2D angle is -(q2 + ... + qk). Shoulder and elbow links sit at n . p = 0 in the DH model
and are projected onto the plane (they are drawn for contacts, not simulated in 3D).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.arm_description import ArmDescription
from hyreach.errors import ConfigError
from hyreach.rigid_fk import rigid_fk, soft_base_frames
from hyreach.se3 import Array, axis_angle_to_matrix

LinkSegment = tuple[tuple[float, float], tuple[float, float], float]  # a, b (2D m), radius (m)


def rot2(angle: float) -> Array:
    """2D rotation matrix (2, 2) by `angle` rad (counter-clockwise)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class PlanarGeometry:
    """The plane and the rigid arm in it.

    `n`, `h` (3,) are the plane normal and its in-plane horizontal axis (world), `offset` (m)
    is n . p for every point of the plane. `pivots` (3, 2) are the joint 2, 3, 4 axes in 2D at
    the reference configuration; `base_link` is the static column and `links` the segments of
    the upper arm, forearm and wrist bodies in their local 2D coordinates (pivot at the
    origin). `soft_base` (2,) and `tangent` (2,) are the soft segment's base point and unit
    tangent in 2D at the reference, `R_ref` (3, 3) the world orientation of the soft base (and of
    the straight tip) at the reference. `e_base` (2,) is the in-plane direction, in the soft
    base frame's xy plane, and `bend_sign` (+-1) the 2D turn from the tangent to it.
    """

    n: Array
    h: Array
    offset: float
    pivots: Array
    base_link: LinkSegment
    links: tuple[tuple[LinkSegment, ...], ...]
    soft_base: Array
    tangent: Array
    R_ref: Array
    e_base: Array
    bend_sign: float

    def to_2d(self, p_world: Array) -> Array:
        """World points (..., 3) m -> 2D plane coordinates (..., 2) (the normal part dropped)."""
        return _project(np.asarray(p_world, dtype=float), self.h)

    def to_3d(self, p_2d: Array) -> Array:
        """2D plane coordinates (..., 2) -> world points (..., 3) m on the plane."""
        p = np.asarray(p_2d, dtype=float)
        ez = np.array([0.0, 0.0, 1.0])
        return p[..., :1] * self.h + p[..., 1:2] * ez + self.offset * self.n

    def rotation(self, angle: float) -> Array:
        """World orientation (3, 3) of a body whose 2D angle is `angle` rad (0 at reference)."""
        return axis_angle_to_matrix(-angle * self.n) @ self.R_ref

    def pose_3d(self, p_2d: Array, angle: float) -> Array:
        """T_world (4, 4) of a point of the plane carried by a body at 2D `angle`."""
        T = np.eye(4)
        T[:3, :3] = self.rotation(angle)
        T[:3, 3] = self.to_3d(p_2d)
        return T

    def body_poses(self, q3: Array) -> tuple[Array, Array]:
        """2D angles (3,) rad and pivot positions (3, 2) m of the upper arm, forearm and wrist
        bodies for joint values q3 = (shoulder_lift, elbow, wrist_1) rad."""
        angles = -np.cumsum(np.asarray(q3, dtype=float))
        pos = np.empty((3, 2))
        pos[0] = self.pivots[0]
        for k in (1, 2):
            pos[k] = pos[k - 1] + rot2(angles[k - 1]) @ (self.pivots[k] - self.pivots[k - 1])
        return angles, pos

    def in_plane_bending(self, net_bending_kpa: Array) -> float:
        """The in-plane net bending pressure (kPa) as a signed 2D torque sense, for the chambers'
        net bending vector sum_i p_i u_i (2,) kPa in the soft base frame. Its in-plane
        component is kept (the out-of-plane one is dropped) and negated, so that the torque
        bends the tip away from the pressurised side, as in `hyreach.cc_model`."""
        return float(-self.bend_sign * (np.asarray(net_bending_kpa) @ self.e_base))


def _project(p_world: Array, h: Array) -> Array:
    return np.stack([p_world @ h, p_world[..., 2]], axis=-1)


def _segment(a: Array, b: Array, pivot: Array, radius: float) -> LinkSegment:
    pa, pb = a - pivot, b - pivot
    return (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1])), float(radius)


def planar_geometry(
    arm: ArmDescription, pan: float, wrist_2: float, wrist_3: float
) -> PlanarGeometry:
    """Derive the plane and the planar arm from hyreach's DH model with the three out-of-plane
    joints fixed at `pan`, `wrist_2`, `wrist_3` (rad). Raises `ConfigError` if the flange axis
    does not stay in the plane (wrist_2 not +-pi/2)."""
    q_ref = np.array([[pan, 0.0, 0.0, 0.0, wrist_2, wrist_3]])
    frames = rigid_fk(q_ref, arm)[0]  # (7, 4, 4)
    soft = soft_base_frames(frames[-1:], arm)[0]
    n = frames[1, :3, 2]
    if not (np.allclose(frames[2, :3, 2], n) and np.allclose(frames[3, :3, 2], n)):
        raise ConfigError("joints 2, 3 and 4 of the arm description are not parallel")
    z_tip = soft[:3, 2]
    if abs(float(n @ z_tip)) > 1e-9:
        raise ConfigError(
            f"with wrist_2 = {wrist_2} the flange axis leaves the arm's plane; use +-pi/2"
        )
    h = np.cross(n, [0.0, 0.0, 1.0])
    h /= np.linalg.norm(h)
    origins = np.concatenate([frames[:, :3, 3], soft[None, :3, 3]])  # (8, 3)
    offset = float(n @ origins[4])
    o2 = _project(origins, h)
    radii = arm.rigid.link_radii
    pivots = o2[1:4].copy()
    wrist = tuple(_segment(o2[i], o2[i + 1], pivots[2], radii[i]) for i in range(3, 7))
    links = (
        (_segment(o2[1], o2[2], pivots[0], radii[1]),),
        (_segment(o2[2], o2[3], pivots[1], radii[2]),),
        wrist,
    )
    tangent = _project(z_tip, h)
    e_world = np.cross(n, z_tip)  # in the plane, normal to the tangent
    e_base = (soft[:3, :3].T @ e_world)[:2]
    e_2d = _project(e_world, h)
    bend_sign = float(np.sign(tangent[0] * e_2d[1] - tangent[1] * e_2d[0]))
    return PlanarGeometry(
        n=n,
        h=h,
        offset=offset,
        pivots=pivots,
        base_link=_segment(o2[0], o2[1], np.zeros(2), radii[0]),
        links=links,
        soft_base=o2[7],
        tangent=tangent / np.linalg.norm(tangent),
        R_ref=soft[:3, :3].copy(),
        e_base=e_base / np.linalg.norm(e_base),
        bend_sign=bend_sign,
    )
