"""URDF of the hybrid arm, generated from the arm description.

Link frames: `link_i` (i = 1..6) is DH frame i-1 rotated by joint i, so joint i turns about its
own z axis and DH frame i sits at (a_i, 0, d_i) with roll alpha_i in it. `flange` is DH frame 6,
`mount` carries the adapter, then the soft chain `soft_0..soft_{n-1}` with revolute joints whose
axes alternate x, y, x, ... and `tip` whose frame is the soft tip (z: the tip tangent). The first
joint sits half a link above the soft base and the last link is half as long, so the joints lie
at the midpoints of n equal arc pieces. In the Rigid Only variant the chain is one fixed link of
the same length. The file loads in any URDF tool (RViz, other simulators); the chamber physics
(spring torques, pressure moments) is applied by the backend, not described in URDF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from sim_backend.config import SoftPhysics

RIGID_MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # kg, UR5e-class
RIGID_RGBA = "0.62 0.66 0.72 1"
SOFT_RGBA = "0.93 0.88 0.84 1"


@dataclass(frozen=True)
class ArmLayout:
    """Names of the generated links/joints in order, for the backend to index them."""

    rigid_joints: tuple[str, ...]
    soft_joints: tuple[str, ...]
    soft_joint_axes: tuple[int, ...]  # 0: about x, 1: about y
    rigid_links: tuple[str, ...]
    soft_links: tuple[str, ...]
    tip_link: str = "tip"


def _fmt(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _segment_origin(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origin (xyz, rpy) placing a z-aligned primitive between `start` and `end`."""
    v = end - start
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        return (start + end) / 2, np.zeros(3)
    d = v / n
    pitch = math.atan2(math.hypot(d[0], d[1]), d[2])
    yaw = math.atan2(d[1], d[0])
    return (start + end) / 2, np.array([0.0, pitch, yaw])


def _inertia_cylinder(m: float, r: float, h: float, scale: float = 1.0) -> str:
    ixx = scale * m * (3 * r * r + h * h) / 12
    izz = scale * m * r * r / 2
    return f'<inertia ixx="{ixx:.6g}" iyy="{ixx:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'


def _link(
    name: str,
    m: float,
    r: float,
    seg: np.ndarray,
    rgba: str,
    capsule: bool = True,
    start: float = 0.0,
    inertia_scale: float = 1.0,
) -> str:
    """A link whose body runs along `seg` from the link origin, optionally starting `start`
    metres along it."""
    n = float(np.linalg.norm(seg))
    a = seg * (start / n) if n > 0 else np.zeros(3)
    h = max(n - start, 1e-3)
    xyz, rpy = _segment_origin(a, seg)
    geom = (
        f'<capsule radius="{r:.6g}" length="{h:.6g}"/>'
        if capsule
        else f'<cylinder radius="{r:.6g}" length="{h:.6g}"/>'
    )
    origin = f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>'
    return (
        f'<link name="{name}">'
        f'<inertial><origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><mass value="{m:.6g}"/>'
        f"{_inertia_cylinder(m, r, h, inertia_scale)}</inertial>"
        f'<visual>{origin}<geometry>{geom}</geometry><material name="{name}_m">'
        f'<color rgba="{rgba}"/></material></visual>'
        f"<collision>{origin}<geometry>{geom}</geometry></collision></link>"
    )


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: np.ndarray,
    rpy: np.ndarray,
    axis: str = "0 0 1",
    limits: tuple[float, float, float, float] | None = None,
) -> str:
    lim = ""
    if limits is not None:
        lo, hi, effort, vel = limits
        lim = (
            f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:.6g}" velocity="{vel:.6g}"/>'
        )
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><axis xyz="{axis}"/>{lim}</joint>'
    )


def build_urdf(
    arm: ArmDescription, soft: SoftPhysics, rigid_only: bool = False
) -> tuple[str, ArmLayout]:
    """The arm's URDF text and the names of its parts."""
    parts: list[str] = [f'<?xml version="1.0"?><robot name="hyreach_{arm.rigid.name}">']
    parts.append(
        '<link name="base"><inertial><mass value="4.0"/><inertia ixx="0.01" iyy="0.01" '
        'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )
    joints = arm.rigid.joints
    radii = arm.rigid.link_radii
    rigid_joints, rigid_links = [], ["base"]
    parent = "base"
    for i, j in enumerate(joints):
        name = f"link_{i + 1}"
        seg = np.array([j.a, 0.0, j.d])
        if i == 0:
            # The base column is a cylinder starting just above the table, so it never touches it.
            parts.append(_link(name, RIGID_MASSES[i], radii[i], seg, RIGID_RGBA, False, 0.005))
        else:
            parts.append(_link(name, RIGID_MASSES[i], radii[i], seg, RIGID_RGBA))
        if i == 0:
            xyz, rpy = np.zeros(3), np.zeros(3)
        else:
            prev = joints[i - 1]
            xyz, rpy = np.array([prev.a, 0.0, prev.d]), np.array([prev.alpha, 0.0, 0.0])
        jn = f"joint_{i + 1}"
        parts.append(
            _joint(
                jn,
                "revolute",
                parent,
                name,
                xyz,
                rpy,
                limits=(j.lower, j.upper, j.max_effort, j.max_velocity),
            )
        )
        rigid_joints.append(jn)
        rigid_links.append(name)
        parent = name
    last = joints[-1]
    parts.append(
        '<link name="flange"><inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" '
        'izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )
    parts.append(
        _joint(
            "flange_fixed",
            "fixed",
            parent,
            "flange",
            np.array([last.a, 0.0, last.d]),
            np.array([last.alpha, 0.0, 0.0]),
        )
    )
    mount = np.array([0.0, 0.0, arm.rigid.mount_length])
    parts.append(_link("mount", 0.1, radii[-1], mount, RIGID_RGBA))
    parts.append(_joint("mount_fixed", "fixed", "flange", "mount", np.zeros(3), np.zeros(3)))
    rigid_links += ["flange", "mount"]

    L, r = arm.soft.length, arm.soft.radius
    soft_joints: list[str] = []
    soft_links: list[str] = []
    axes: list[int] = []
    if rigid_only:
        parts.append(_link("soft_0", soft.mass, r, np.array([0.0, 0.0, L]), RIGID_RGBA))
        parts.append(_joint("soft_fixed", "fixed", "mount", "soft_0", mount, np.zeros(3)))
        rigid_links.append("soft_0")
        tip_parent, tip_offset = "soft_0", L
    else:
        n = soft.n_links
        h = L / n
        link_mass = soft.mass / n
        prev_link, offset = "mount", mount + np.array([0.0, 0.0, h / 2])
        for k in range(n):
            length = h if k < n - 1 else h / 2
            name = f"soft_{k}"
            m = link_mass if k < n - 1 else link_mass / 2
            parts.append(
                _link(
                    name,
                    m,
                    r,
                    np.array([0.0, 0.0, length]),
                    SOFT_RGBA,
                    capsule=False,
                    inertia_scale=soft.inertia_scale,
                )
            )
            axis = k % 2
            jn = f"soft_joint_{k}"
            parts.append(
                _joint(
                    jn,
                    "revolute",
                    prev_link,
                    name,
                    offset,
                    np.zeros(3),
                    axis="1 0 0" if axis == 0 else "0 1 0",
                    limits=(-soft.joint_limit, soft.joint_limit, 50.0, 20.0),
                )
            )
            soft_joints.append(jn)
            soft_links.append(name)
            axes.append(axis)
            prev_link, offset = name, np.array([0.0, 0.0, length])
        tip_parent, tip_offset = prev_link, h / 2
    tip_mass = max(soft.tip_mass, 1e-3)
    parts.append(
        f'<link name="tip"><inertial><mass value="{tip_mass:.6g}"/>'
        f"{_inertia_cylinder(tip_mass, 0.01, 0.01, soft.inertia_scale)}</inertial></link>"
    )
    parts.append(
        _joint(
            "tip_fixed", "fixed", tip_parent, "tip", np.array([0.0, 0.0, tip_offset]), np.zeros(3)
        )
    )
    parts.append("</robot>")
    layout = ArmLayout(
        rigid_joints=tuple(rigid_joints),
        soft_joints=tuple(soft_joints),
        soft_joint_axes=tuple(axes),
        rigid_links=tuple(rigid_links),
        soft_links=tuple(soft_links),
    )
    assert len(rigid_joints) == N_JOINTS
    return "\n".join(parts) + "\n", layout
