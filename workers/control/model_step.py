"""The arm model's local inverse: a closed-loop correction step where the network was not
trained.

The planner's configurations can lie far outside the controller's training sweep (a clutter
reach ends with wrist_1 at -4.0 rad and wrist_3 at -1.3 rad; the sweep covers -3.09..-1.99 and
-0.30..0.30), and there the network's differences are not a local inverse. The model's forward
kinematics (exact rigid chain, CC soft segment) is biased but smooth, and a bias cancels in a
Jacobian: one damped least-squares step on the six joints (pressures kept, so the soft segment
keeps its planned bend) moves the sensed tip towards the goal while the sensed error closes the
loop, as with the network.
"""

from __future__ import annotations

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.se3 import Array

JOINT_STEP = 1e-4  # rad: finite-difference step of the Jacobian
DAMPING = 1e-3  # damped least squares (m): keeps the step small near singular postures
ROTATION_WEIGHT = 0.05  # m per rad: how much keeping the tip's orientation counts


def model_jacobian(u: Array, arm: ArmDescription) -> Array:
    """The model tip's (6, 6) Jacobian at actuations `u` (9,): rows d position (m) and d
    rotation vector (rad, world axes), columns the six joints (rad); pressures fixed."""
    u = np.asarray(u, dtype=float)
    batch = np.repeat(u[None], N_JOINTS + 1, axis=0)
    batch[1:, :N_JOINTS] += JOINT_STEP * np.eye(N_JOINTS)
    T = tip_pose(batch, arm)
    J = np.empty((6, N_JOINTS))
    J[:3] = (T[1:, :3, 3] - T[0, :3, 3]).T / JOINT_STEP
    for j in range(N_JOINTS):  # R_j R_0^T ~ I + [w]x for a small rotation w
        dR = T[j + 1, :3, :3] @ T[0, :3, :3].T
        J[3:, j] = 0.5 * np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
    J[3:] /= JOINT_STEP
    return J


def model_step(u: Array, position_error: Array, arm: ArmDescription) -> Array:
    """The joint change (9,) (rad; zero pressure change) that moves the model tip by
    `position_error` (3,) m, world frame, while keeping its orientation, by damped least
    squares on `model_jacobian` at `u` (9,)."""
    J = model_jacobian(u, arm)
    W = np.diag([1.0, 1.0, 1.0] + [ROTATION_WEIGHT] * 3)
    A = W @ J
    b = W @ np.r_[np.asarray(position_error, float), np.zeros(3)]
    dq = np.linalg.solve(A.T @ A + DAMPING**2 * np.eye(N_JOINTS), A.T @ b)
    return np.r_[dq, np.zeros(len(u) - N_JOINTS)]
