"""Calibrating the CC model against an arm backend, and measuring the model's tip error.

The procedure is what one would do on the bench with real hardware: hold the rigid arm still,
step the chamber pressures over a grid, and after each settles take the tip pose sensor's
reading and the joint readings. The soft-base frame comes from the rigid FK of the joint
readings; the CC arc through the sensed tip gives the curvature; the pressure -> curvature map
is fitted to those. Only what a robot can measure is used.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.cc_model import cc_from_tip_position, net_bending
from hyreach.rigid_fk import rigid_fk, soft_base_frames
from hyreach.se3 import Array, inverse
from hyreach.soft_calibration import CurvatureFit, ErrorSummary, fit_curvature_map, summarise_errors
from sim_backend.protocol import ArmBackend

# Joint angles (rad) that hang the soft segment straight down in front of the arm, so gravity
# acts along it and the fit sees the chambers, not the sag.
HANGING_JOINTS = (2.8409, -1.6436, 1.2423, -1.1694, -1.5708, 0.0)  # tip at (0.45, 0, 0.40)
# Representative working poses around the scenes' home (where the planner lives with the model).
WORKING_JOINTS = (
    (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0),
    (2.9, -1.8, 2.0, -2.2, -1.4, 0.5),
    (2.3, -2.3, 2.5, -2.9, -0.9, -0.4),
    (2.6138, -1.7, 1.9, -1.6, -1.5708, 0.0),
)


def pressure_grid(levels: int, p_max: float) -> Array:
    """All chamber pressure triples (L^3, 3) kPa with each chamber on `levels` even steps."""
    steps = np.linspace(0.0, p_max, levels)
    return np.array(list(itertools.product(steps, repeat=3)))


@dataclass(frozen=True)
class Sample:
    """One settled measurement: applied actuation (9,), sensed T_world_tip (4, 4), joints (6,)."""

    u: Array
    T_world_tip: Array
    joints: Array


def measure(backend: ArmBackend, joints: Iterable[float], pressures: Array) -> list[Sample]:
    """Hold the rigid arm at `joints` and visit each pressure triple (P, 3)."""
    q = np.asarray(tuple(joints), dtype=float)
    out = []
    for p in pressures:
        rep = backend.actuate(np.r_[q, p])
        js = backend.joint_state()
        out.append(Sample(u=rep.applied, T_world_tip=rep.pose.T_world_tip, joints=js.positions))
    return out


def fit_from_samples(samples: list[Sample], arm: ArmDescription, degree: int = 3) -> CurvatureFit:
    """Fit the pressure -> curvature map to measured samples."""
    joints = np.array([s.joints for s in samples])
    T_base = soft_base_frames(rigid_fk(joints, arm)[:, -1], arm)
    T_tip = np.array([s.T_world_tip for s in samples])
    p_base_tip = np.einsum(
        "bij,bj->bi", inverse(T_base), np.c_[T_tip[:, :3, 3], np.ones(len(samples))]
    )[:, :3]
    kappa, _ = cc_from_tip_position(p_base_tip)
    m, _ = net_bending(np.array([s.u[N_JOINTS:] for s in samples]), arm.soft)
    return fit_curvature_map(m, kappa, degree)


def model_errors(samples: list[Sample], arm: ArmDescription) -> Array:
    """Distance (m) between the CC model's tip (from the measured joints and applied pressures)
    and the sensed tip, per sample."""
    u = np.array([np.r_[s.joints, s.u[N_JOINTS:]] for s in samples])
    model = tip_pose(u, arm)[:, :3, 3]
    sensed = np.array([s.T_world_tip[:3, 3] for s in samples])
    return np.linalg.norm(model - sensed, axis=1)


@dataclass(frozen=True)
class CalibrationReport:
    """The fitted map and the model's tip error at the hanging pose and over working poses."""

    fit: CurvatureFit
    hanging: ErrorSummary
    working: ErrorSummary
    levels: int
    n_poses: int


def calibrate(
    backend: ArmBackend,
    scene: str = "open",
    levels: int = 5,
    n_poses: int = 4,
    seed: int = 0,
    degree: int = 3,
) -> CalibrationReport:
    """Fit the map at the hanging pose, then measure the calibrated model's tip error over the
    pressure grid at the hanging pose and at `n_poses` working poses."""
    backend.reset(scene, seed)
    grid = pressure_grid(levels, backend.arm.soft.pressure_max)
    hanging = measure(backend, HANGING_JOINTS, grid)
    fit = fit_from_samples(hanging, backend.arm, degree)
    arm = backend.arm.model_copy(
        update={"soft": backend.arm.soft.model_copy(update={"curvature_coeffs": fit.coeffs})}
    )
    working: list[Sample] = []
    for joints in WORKING_JOINTS[:n_poses]:
        working += measure(backend, joints, grid)
    return CalibrationReport(
        fit=fit,
        hanging=summarise_errors(model_errors(hanging, arm)),
        working=summarise_errors(model_errors(working, arm)),
        levels=levels,
        n_poses=n_poses,
    )
