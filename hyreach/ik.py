"""Hybrid-arm inverse kinematics on the model (rigid DH + CC soft segment): damped least
squares over all nine actuations towards a tip position and approach direction."""

from __future__ import annotations

import numpy as np

from hyreach.arm_description import ArmDescription
from hyreach.ik_kernel import dls_solve
from hyreach.se3 import Array


def solve_ik(
    arm: ArmDescription,
    p_goal: Array,
    a_goal: Array,
    seeds: Array,
    lower: Array,
    upper: Array,
    iterations: int = 100,
    damping: float = 1e-3,
    w_dir: float = 0.05,
) -> tuple[Array, Array, Array]:
    """Solve from each seed (S, 9) (compiled, one seed after another); returns (solutions
    (S, 9) within [lower, upper], position errors (S,) m, tangent angle errors (S,) rad).
    `w_dir` weighs the tangent error (unitless) against the position error (m)."""
    goal = np.r_[np.asarray(p_goal, float), np.asarray(a_goal, float) / np.linalg.norm(a_goal)]
    u, res = dls_solve(
        np.ascontiguousarray(seeds, dtype=np.float64),
        goal,
        w_dir,
        np.asarray(lower, float),
        np.asarray(upper, float),
        np.ascontiguousarray(arm.dh),
        arm.rigid.mount_length,
        np.ascontiguousarray(arm.soft.chamber_dirs),
        arm.soft.pressure_max,
        np.asarray(arm.soft.curvature_coeffs, float),
        arm.soft.length,
        iterations,
        damping,
        0.2,
    )
    return u, res[:, 0], res[:, 1]
