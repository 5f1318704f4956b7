"""Fitting the pressure -> curvature map."""

import numpy as np
import pytest

from hyreach import CalibrationError
from hyreach.soft_calibration import fit_curvature_map, summarise_errors


def test_recovers_a_known_monotone_map():
    m = np.linspace(0, 1, 40)
    kappa = 15.0 * m + 2.0 * m**2 - 1.0 * m**3
    fit = fit_curvature_map(m, kappa, degree=3)
    np.testing.assert_allclose(fit.coeffs, [15.0, 2.0, -1.0], atol=1e-8)
    assert fit.rms < 1e-8 and fit.n == 40


def test_a_folding_fit_falls_back_to_a_lower_degree():
    rng = np.random.default_rng(0)
    m = rng.uniform(0, 1, 30)
    kappa = 30 * m - 25 * m**2  # folds back above m = 0.6
    fit = fit_curvature_map(m, kappa, degree=2)
    assert len(fit.coeffs) == 1 and fit.coeffs[0] > 0


def test_too_few_or_too_narrow_samples_are_refused():
    with pytest.raises(CalibrationError, match="too few"):
        fit_curvature_map(np.array([0.1, 0.12, 0.13]), np.array([1.0, 1.1, 1.2]))
    with pytest.raises(CalibrationError, match="equal in length"):
        fit_curvature_map(np.zeros(4), np.zeros(5))


def test_error_summary_in_centimetres():
    s = summarise_errors(np.array([0.01, 0.02, 0.03, 0.04]))
    assert s.median_cm == pytest.approx(2.5) and s.max_cm == pytest.approx(4.0) and s.n == 4
