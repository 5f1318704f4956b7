"""The calibration routine against the simulated arm (small grid)."""

import numpy as np

from sim_backend.calibration import (
    HANGING_JOINTS,
    calibrate,
    fit_from_samples,
    measure,
    pressure_grid,
)
from sim_backend.pybullet.backend import PyBulletArm


def test_calibration_fits_a_rising_map_with_centimetre_model_error():
    with PyBulletArm() as arm:
        report = calibrate(arm, levels=3, n_poses=1)
    assert report.fit.coeffs[0] > 5  # curvature grows with pressure
    k_full = sum(c for c in report.fit.coeffs)
    assert 8 < k_full < 25  # full single-chamber pressure bends roughly 90..290 degrees over 0.2 m
    assert report.hanging.median_cm < 3 and report.working.median_cm < 5
    assert report.hanging.n == 27 and report.working.n == 27


def test_the_fit_uses_only_sensed_quantities():
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        grid = pressure_grid(2, arm.arm.soft.pressure_max)
        samples = measure(arm, HANGING_JOINTS, grid)
        fit = fit_from_samples(samples, arm.arm, degree=1)
    assert len(samples) == 8 and all(s.T_world_tip.shape == (4, 4) for s in samples)
    assert np.isfinite(fit.coeffs).all()
