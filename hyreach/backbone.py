"""Model forward kinematics of the whole hybrid arm (rigid DH chain + CC soft segment) and the
backbone point sampling the planner checks against the occupancy grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.arm_description import N_ACTUATIONS, N_JOINTS, ArmDescription
from hyreach.cc_model import cc_transform, pressures_to_cc
from hyreach.rigid_fk import rigid_fk, soft_base_frames
from hyreach.se3 import Array


def _check_actuations(u: Array) -> Array:
    u = np.asarray(u, dtype=float)
    if u.ndim == 1:
        u = u[None]
    if u.ndim != 2 or u.shape[1] != N_ACTUATIONS:
        raise ValueError(f"actuations must have shape (B, {N_ACTUATIONS}), got {u.shape}")
    return u


def soft_frames(u: Array, arm: ArmDescription, s: Array) -> Array:
    """World frames (B, S, 4, 4) of the CC soft backbone at arc lengths `s` (S,) metres, for
    actuations `u` (B, 9)."""
    u = _check_actuations(u)
    T_flange = rigid_fk(u[:, :N_JOINTS], arm)[:, -1]
    T_base = soft_base_frames(T_flange, arm)
    kappa, phi = pressures_to_cc(u[:, N_JOINTS:], arm.soft)
    local = cc_transform(kappa[:, None], phi[:, None], np.asarray(s)[None, :])
    return np.matmul(T_base[:, None], local)  # (B, 1, 4, 4) @ (B, S, 4, 4); einsum is 6x slower


def tip_pose(u: Array, arm: ArmDescription) -> Array:
    """Model tip pose T_world_tip (B, 4, 4) for actuations (B, 9) (rad, kPa)."""
    return soft_frames(u, arm, np.array([arm.soft.length]))[:, 0]


@dataclass(frozen=True)
class Backbone:
    """Backbone samples for a batch: `points` (B, N, 3) world metres, `is_soft` (N,) bool, and
    `radii` (N,) metres (the capsule radius of the link each point lies on)."""

    points: Array
    is_soft: Array
    radii: Array


def rigid_polyline(u: Array, arm: ArmDescription) -> Array:
    """The rigid backbone polyline (B, 8, 3): base origin, the six DH frame origins and the soft
    segment base, in world metres."""
    u = _check_actuations(u)
    frames = rigid_fk(u[:, :N_JOINTS], arm)
    soft_base = soft_base_frames(frames[:, -1], arm)
    return np.concatenate([frames[:, :, :3, 3], soft_base[:, None, :3, 3]], axis=1)


def backbone_points(u: Array, arm: ArmDescription) -> Backbone:
    """Sample the backbone for actuations (B, 9): `n_rigid` points uniformly by arc length along
    the rigid polyline (both ends included) and `n_soft` points along the CC arc (soft base
    excluded, tip included)."""
    u = _check_actuations(u)
    poly = rigid_polyline(u, arm)  # (B, 8, 3)
    seg_len = np.linalg.norm(np.diff(poly, axis=1), axis=2)  # (B, 7); constant for a rigid arm
    nominal = seg_len[0]
    cum = np.concatenate([[0.0], np.cumsum(nominal)])
    n_rigid, n_soft = arm.backbone.n_rigid, arm.backbone.n_soft
    s_rigid = np.linspace(0.0, cum[-1], n_rigid)
    seg = np.clip(np.searchsorted(cum, s_rigid, side="right") - 1, 0, len(nominal) - 1)
    frac = (s_rigid - cum[seg]) / np.where(nominal[seg] > 0, nominal[seg], 1.0)
    rigid_pts = poly[:, seg] + frac[None, :, None] * (poly[:, seg + 1] - poly[:, seg])
    s_soft = np.linspace(0.0, arm.soft.length, n_soft + 1)[1:]
    soft_pts = soft_frames(u, arm, s_soft)[:, :, :3, 3]
    radii = np.concatenate(
        [np.asarray(arm.rigid.link_radii)[seg], np.full(n_soft, arm.soft.radius)]
    )
    is_soft = np.concatenate([np.zeros(n_rigid, bool), np.ones(n_soft, bool)])
    return Backbone(
        points=np.concatenate([rigid_pts, soft_pts], axis=1), is_soft=is_soft, radii=radii
    )
