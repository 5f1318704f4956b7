"""Compiled damped-least-squares IK for the hybrid arm model: tip position and tangent as a
function of the nine actuations, with the analytic Jacobian for the joints (revolute axes of
the DH chain) and a central difference for the three pressures (through the CC model)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workers.planning.kernels import arc_point, cc_params


@njit(cache=True)
def _cc_local(p, dirs, p_max, coeffs, length):
    """Tip position and tangent in the soft base frame for pressures p (3,) kPa."""
    kappa, cphi, sphi = cc_params(p[0], p[1], p[2], dirs, p_max, coeffs)
    radial, axial = arc_point(kappa, length)
    th = kappa * length
    out = np.empty(6)
    out[0], out[1], out[2] = cphi * radial, sphi * radial, axial
    out[3], out[4], out[5] = cphi * math.sin(th), sphi * math.sin(th), math.cos(th)
    return out


@njit(cache=True)
def _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J):
    """Tip position and tangent (6,) for u (9,); fills J (6, 9)."""
    R = np.eye(3)
    o = np.zeros(3)
    axes = np.empty((6, 3))
    origins = np.empty((6, 3))
    for j in range(6):
        axes[j] = R[:, 2]
        origins[j] = o
        ct, st = math.cos(u[j]), math.sin(u[j])
        d, a, al = dh[j, 0], dh[j, 1], dh[j, 2]
        ca, sa = math.cos(al), math.sin(al)
        M = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
        o = o + R @ np.array([a * ct, a * st, d])
        R = R @ M
    base = o + R[:, 2] * mount
    loc = _cc_local(u[6:9], dirs, p_max, coeffs, length)
    tip = base + R @ loc[:3]
    tan = R @ loc[3:]
    for j in range(6):
        z = axes[j]
        r = tip - origins[j]
        J[0, j] = z[1] * r[2] - z[2] * r[1]
        J[1, j] = z[2] * r[0] - z[0] * r[2]
        J[2, j] = z[0] * r[1] - z[1] * r[0]
        J[3, j] = z[1] * tan[2] - z[2] * tan[1]
        J[4, j] = z[2] * tan[0] - z[0] * tan[2]
        J[5, j] = z[0] * tan[1] - z[1] * tan[0]
    h = 1e-3 * p_max
    for c in range(3):
        pp = u[6:9].copy()
        pm = u[6:9].copy()
        pp[c] += h
        pm[c] -= h
        dl = (
            _cc_local(pp, dirs, p_max, coeffs, length) - _cc_local(pm, dirs, p_max, coeffs, length)
        ) / (2 * h)
        J[0:3, 6 + c] = R @ dl[:3]
        J[3:6, 6 + c] = R @ dl[3:]
    out = np.empty(6)
    out[:3] = tip
    out[3:] = tan
    return out


@njit(cache=True)
def dls_solve(
    seeds,
    goal,
    w_dir,
    lower,
    upper,
    dh,
    mount,
    dirs,
    p_max,
    coeffs,
    length,
    iterations,
    damping,
    max_step,
):
    """Damped least squares from every seed (S, 9); pressures are scaled by p_max internally.
    Returns solutions (S, 9) within [lower, upper] and residual (S, 2): position error (m) and
    tangent angle error (rad)."""
    S = seeds.shape[0]
    out = np.empty((S, 9))
    res = np.empty((S, 2))
    J = np.empty((6, 9))
    scale = np.ones(9)
    scale[6:] = p_max
    for s in range(S):
        u = np.minimum(np.maximum(seeds[s], lower), upper)
        for _ in range(iterations):
            f = _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J)
            r = np.empty(6)
            r[:3] = f[:3] - goal[:3]
            r[3:] = w_dir * (f[3:] - goal[3:])
            if (
                math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2) < 2e-4
                and math.sqrt(r[3] ** 2 + r[4] ** 2 + r[5] ** 2) < 2e-3 * w_dir
            ):
                break
            Js = J.copy()
            Js[3:, :] *= w_dir
            for c in range(9):
                Js[:, c] *= scale[c]
            A = Js @ Js.T + damping * np.eye(6)
            dx = -(Js.T @ np.linalg.solve(A, r))
            for c in range(9):
                step = min(max(dx[c], -max_step), max_step)
                u[c] = min(max(u[c] + step * scale[c], lower[c]), upper[c])
        f = _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J)
        out[s] = u
        res[s, 0] = math.sqrt((f[0] - goal[0]) ** 2 + (f[1] - goal[1]) ** 2 + (f[2] - goal[2]) ** 2)
        dot = f[3] * goal[3] + f[4] * goal[4] + f[5] * goal[5]
        res[s, 1] = math.acos(min(1.0, max(-1.0, dot)))
    return out, res
