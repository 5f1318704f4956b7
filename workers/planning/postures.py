"""Posture seeds for goal IK: whole-arm configurations (9,) that put the soft segment's base in
free space and bend the segment from there to the goal, for damped least squares to refine.

Random seeds leave the choice of posture to IK, and IK converges to the one nearest its seed:
around a goal deep in foliage, or behind a board's hole, nearly all of those put the wrist in
the obstacle. The nine actuations leave four degrees of redundancy for a tip pose (position +
tangent), and the soft segment spends them: for a bend angle theta and a bending plane turned
psi about the tip tangent a, the constant-curvature arc of length L ends at the goal with
tangent a exactly when its base sits at

    b = p - L sinc(theta / 2) c,   c = (a + t_b) / |a + t_b|,   t_b = cos(theta) a - sin(theta) e,

with e the unit normal of a in the bending plane (the chord c bisects the two end tangents).
So the search draws (theta, psi), keeps the base placements whose base, mount and wrist lie
in free space by the grid's clearance and whose arc stays out of blocked voxels, solves the
rigid arm to the base (position and axis, pressures zero), and adds the pressures that bend
the segment by theta towards the goal.
"""

from __future__ import annotations

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.cc_model import cc_to_pressures
from hyreach.ik_kernel import dls_solve
from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker

MAX_BEND = 2.4  # rad: bends drawn up to this (the calibrated segment reaches ~3.1 at 100 kPa)
BEHIND = (0.0, 0.06, 0.14)  # m behind the soft base along -t_b: base, mount/flange, wrist
WRIST_NEED = 0.05  # m: clearance the base, mount and wrist points need (their link radii)
DRAWS_PER_SEED = 24  # placements drawn per seed wanted, before the clearance filters
ARC_POINTS = 10  # samples along each placement's arc for its soft-clearance filter
ARC_SLACK = 0.004  # m beyond the checker's motion margin: the filter reads one voxel per point


def perpendicular_basis(a: Array) -> tuple[Array, Array]:
    """Two unit vectors (3,) that make a right-handed orthonormal frame with the unit `a`."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(a, e1)


def base_placements(
    p: Array, a: Array, theta: Array, psi: Array, length: float
) -> tuple[Array, Array, Array]:
    """Soft base points (N, 3) m, base tangents t_b (N, 3) and in-plane bend directions at the
    base w (N, 3) (where the arc curves towards, perpendicular to t_b) for arcs of `length` m
    ending at `p` (3,) with unit tangent `a` (3,), bent by `theta` (N,) rad in the plane turned
    `psi` (N,) rad about a (world frame)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    e1, e2 = perpendicular_basis(a)
    e = np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2  # (N, 3), normal to a
    t_b = np.cos(theta)[:, None] * a - np.sin(theta)[:, None] * e
    c = a + t_b
    c /= np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-12)
    chord = length * np.sinc(theta / 2 / np.pi)
    base = np.asarray(p, float) - chord[:, None] * c
    w = c - np.sum(c * t_b, axis=1, keepdims=True) * t_b
    n = np.linalg.norm(w, axis=1, keepdims=True)
    w = np.where(n > 1e-9, w / np.maximum(n, 1e-12), e)  # straight: any direction
    return base, t_b, w


def _rigid_ik(
    arm: ArmDescription, base: Array, t_b: Array, seeds: Array, lower: Array, upper: Array
) -> tuple[Array, Array]:
    """Joint solutions (N, 9) (pressures zero) putting the soft base at `base` (N, 3) with its
    axis along `t_b` (N, 3), one seed (N, 9) each; and whether each converged (N,)."""
    lo, hi = lower.copy(), upper.copy()
    lo[N_JOINTS:] = hi[N_JOINTS:] = 0.0
    out = np.empty_like(seeds)
    ok = np.empty(len(seeds), dtype=bool)
    for i in range(len(seeds)):
        u, res = dls_solve(
            np.ascontiguousarray(seeds[i : i + 1]),
            np.r_[base[i], t_b[i]],
            0.05,
            lo,
            hi,
            np.ascontiguousarray(arm.dh),
            arm.rigid.mount_length,
            np.ascontiguousarray(arm.soft.chamber_dirs),
            arm.soft.pressure_max,
            np.asarray(arm.soft.curvature_coeffs, float),
            1e-6,  # a segment of no length: the "tip" is the soft base
            80,
            1e-3,
            0.2,
        )
        out[i] = u[0]
        ok[i] = res[0, 0] < 0.005 and res[0, 1] < 0.05
    return out, ok


def arc_points(base: Array, t_b: Array, w: Array, theta: Array, length: float, n: int) -> Array:
    """Points (N, n, 3) m along the arcs of `base_placements`, from just past the base to the
    tip (arc lengths length / n .. length)."""
    s = np.arange(1, n + 1) / n * length  # (n,)
    kappa = theta / length  # (N,)
    ks = kappa[:, None] * s[None, :]
    # sin(ks)/kappa = s sinc(ks), (1 - cos(ks))/kappa = s sin(ks/2) sinc(ks/2)
    axial = s[None, :] * np.sinc(ks / np.pi)
    radial = s[None, :] * np.sin(ks / 2) * np.sinc(ks / 2 / np.pi)
    return base[:, None, :] + axial[..., None] * t_b[:, None, :] + radial[..., None] * w[:, None, :]


def posture_seeds(
    arm: ArmDescription,
    p: Array,
    a: Array,
    n: int,
    lower: Array,
    upper: Array,
    checker: FeasibilityChecker,
    rng: np.random.Generator,
    start: Array | None = None,
) -> Array:
    """Up to `n` seeds (S, 9) for IK to tip position `p` (3,) m with tangent `a` (3,): soft
    base placements (module docstring) whose base, mount and wrist points have `WRIST_NEED` of
    rigid clearance and whose arc passes inside no blocked voxel (how much it touches is left
    to the checker), by the `checker`'s fields, roomiest first; the rigid arm solved to each
    (from a random seed, or with a `start` (9,) for half of them from it or near it) and the
    bend's pressures added.
    Within [lower, upper] (9,)."""
    k = max(n * DRAWS_PER_SEED, 1)
    theta = MAX_BEND * np.sqrt(rng.random(k))  # denser at larger bends (area of the cap)
    psi = rng.uniform(0.0, 2 * np.pi, k)
    base, t_b, w = base_placements(p, a, theta, psi, arm.soft.length)
    behind = base[:, None, :] - t_b[:, None, :] * np.asarray(BEHIND)[None, :, None]
    wrist = checker.rigid_clearance(behind.reshape(-1, 3)).reshape(k, len(BEHIND)).min(axis=1)
    arc = arc_points(base, t_b, w, theta, arm.soft.length, ARC_POINTS)
    soft = checker.soft_clearance(arc.reshape(-1, 3)).reshape(k, ARC_POINTS)
    ok = (wrist >= WRIST_NEED) & (soft.min(axis=1) >= checker.motion_margin + ARC_SLACK)
    keep = np.flatnonzero(ok)
    if len(keep) == 0:
        return np.empty((0, 9))
    keep = keep[np.argsort(-np.minimum(wrist[keep], soft[keep].min(axis=1)), kind="stable")][:n]
    seeds = lower + rng.random((len(keep), 9)) * (upper - lower)
    if start is not None:  # half near the start (its elbow and wrist branch), half anywhere
        near = len(keep) // 2 + 1
        seeds[:near, :N_JOINTS] = start[:N_JOINTS] + rng.normal(0.0, 0.3, (near, N_JOINTS))
        seeds[0] = start
    q, conv = _rigid_ik(arm, base[keep], t_b[keep], np.clip(seeds, lower, upper), lower, upper)
    if not conv.any():
        return np.empty((0, 9))
    q, keep = q[conv], keep[conv]
    R_base = tip_pose(q, arm)[:, :3, :3]  # straight segment: the tip frame is the base frame
    wx = np.einsum("bi,bi->b", R_base[:, :, 0], w[keep])
    wy = np.einsum("bi,bi->b", R_base[:, :, 1], w[keep])
    phi = np.arctan2(wy, wx)
    q[:, N_JOINTS:] = cc_to_pressures(theta[keep] / arm.soft.length, phi, arm.soft)
    return np.clip(q, lower, upper)


__all__ = ["arc_points", "base_placements", "posture_seeds"]
