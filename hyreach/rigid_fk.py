"""Batched forward kinematics of the rigid arm (standard DH)."""

from __future__ import annotations

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.se3 import Array


def dh_transforms(q: Array, dh: Array) -> Array:
    """Per-joint DH transforms T_{i-1,i} (B, 6, 4, 4) for joint angles `q` (B, 6) rad and a DH
    table `dh` (6, 3) with columns d, a, alpha (m, m, rad)."""
    d, a, alpha = dh[:, 0], dh[:, 1], dh[:, 2]
    ct, st = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros((*q.shape, 4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def rigid_fk(q: Array, arm: ArmDescription, T_world_base: Array | None = None) -> Array:
    """Frames of the rigid arm in the world: (B, 6) joint angles (rad) -> (B, 7, 4, 4), where
    index 0 is the base frame and index i the DH frame after joint i (6: the tool flange)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != N_JOINTS:
        raise ValueError(f"rigid_fk expects joint angles of shape (B, {N_JOINTS}), got {q.shape}")
    steps = dh_transforms(q, arm.dh)
    out = np.empty((q.shape[0], N_JOINTS + 1, 4, 4))
    out[:, 0] = np.eye(4) if T_world_base is None else T_world_base
    for i in range(N_JOINTS):
        out[:, i + 1] = out[:, i] @ steps[:, i]
    return out


def soft_base_frames(T_world_flange: Array, arm: ArmDescription) -> Array:
    """Soft-segment base frames (B, 4, 4): the flange frames (B, 4, 4) moved `mount_length`
    metres along their z axis."""
    T = T_world_flange.copy()
    T[:, :3, 3] += T_world_flange[:, :3, 2] * arm.rigid.mount_length
    return T
