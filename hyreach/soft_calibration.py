"""Fitting the soft segment's pressure -> curvature map from measured tip positions, and
summarising the CC model's tip error. Pure functions; the measuring is done by a backend."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.errors import CalibrationError
from hyreach.se3 import Array


@dataclass(frozen=True)
class CurvatureFit:
    """kappa = sum_k coeffs[k] m**(k+1); `rms` is the fit's residual (1/m) over `n` samples."""

    coeffs: tuple[float, ...]
    rms: float
    n: int


def fit_curvature_map(m: Array, kappa: Array, degree: int = 3) -> CurvatureFit:
    """Least-squares fit, without a constant term, of curvature `kappa` (N,) 1/m against net
    bending pressure `m` (N,) in 0..1. The highest degree <= `degree` whose polynomial is
    non-decreasing on [0, 1] is kept (a curvature map must not fold back)."""
    m = np.asarray(m, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    if m.shape != kappa.shape or m.ndim != 1:
        raise CalibrationError(
            f"m and kappa must be 1-D and equal in length, got {m.shape} and {kappa.shape}"
        )
    ok = np.isfinite(m) & np.isfinite(kappa)
    m, kappa = m[ok], kappa[ok]
    if m.size < 3 or np.ptp(m) < 0.2:
        raise CalibrationError(
            "too few calibration samples, or pressures spanning too little range"
        )
    grid = np.linspace(0, 1, 201)
    for deg in range(degree, 0, -1):
        A = np.stack([m ** (k + 1) for k in range(deg)], axis=1)
        coeffs, *_ = np.linalg.lstsq(A, kappa, rcond=None)
        curve = sum(c * grid ** (k + 1) for k, c in enumerate(coeffs))
        if np.all(np.diff(curve) >= -1e-9) and curve[-1] > 0:
            rms = float(np.sqrt(np.mean((A @ coeffs - kappa) ** 2)))
            return CurvatureFit(tuple(float(c) for c in coeffs), rms, int(m.size))
    raise CalibrationError("no monotone curvature map fits the samples")


@dataclass(frozen=True)
class ErrorSummary:
    """Tip-position error statistics in centimetres over `n` samples."""

    median_cm: float
    p95_cm: float
    max_cm: float
    n: int


def summarise_errors(errors_m: Array) -> ErrorSummary:
    """Median, 95th percentile and maximum of tip errors given in metres."""
    e = np.asarray(errors_m, dtype=float) * 100
    if e.size == 0:
        raise CalibrationError("no errors to summarise")
    return ErrorSummary(
        float(np.median(e)), float(np.percentile(e, 95)), float(e.max()), int(e.size)
    )
