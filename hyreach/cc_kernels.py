"""Compiled (numba) constant-curvature primitives of the soft segment, shared by the
planner's feasibility kernel and the model IK: curvature and bending plane from the chamber
pressures, and the arc's offset at an arc length. Units: metres, kPa."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, fastmath=False)
def cc_params(p0, p1, p2, dirs, p_max, coeffs):
    """(kappa 1/m, cos phi, sin phi) of the CC model for chamber pressures p0..p2 (kPa):
    the segment bends away from the net pressurised side; kappa is the calibrated polynomial."""
    vx = (p0 * dirs[0, 0] + p1 * dirs[1, 0] + p2 * dirs[2, 0]) / p_max
    vy = (p0 * dirs[0, 1] + p1 * dirs[1, 1] + p2 * dirs[2, 1]) / p_max
    m = math.sqrt(vx * vx + vy * vy)
    kappa, mk = 0.0, m
    for c in range(coeffs.shape[0]):
        kappa += coeffs[c] * mk
        mk *= m
    if m > 1e-12:
        return kappa, -vx / m, -vy / m
    return kappa, 1.0, 0.0


@njit(cache=True, fastmath=False)
def arc_point(kappa, s):
    """(radial, axial) offset (m) of the CC arc at arc length s, straight-limit safe."""
    th = kappa * s
    if abs(th) < 1e-9:
        return 0.5 * kappa * s * s, s
    return (1.0 - math.cos(th)) / kappa, math.sin(th) / kappa
