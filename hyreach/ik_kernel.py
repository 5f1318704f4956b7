"""Compiled damped-least-squares IK for the hybrid arm model: tip position and tangent as a
function of the nine actuations, with the analytic Jacobian for the joints (revolute axes of
the DH chain) and a central difference for the three pressures (through the CC model).

Nothing is allocated inside the iterations: every array is scratch made once per call, and the
6 x 6 damped normal equations are solved by an in-place Cholesky factorisation."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hyreach.cc_kernels import arc_point, cc_params


@njit(cache=True)
def _cc_tip(p0, p1, p2, dirs, p_max, coeffs, length):
    """Tip position (3) and tangent (3) in the soft base frame for pressures p0..p2 kPa."""
    kappa, cphi, sphi = cc_params(p0, p1, p2, dirs, p_max, coeffs)
    radial, axial = arc_point(kappa, length)
    th = kappa * length
    st = math.sin(th)
    return cphi * radial, sphi * radial, axial, cphi * st, sphi * st, math.cos(th)


@njit(cache=True)
def _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J, f, R, frames):
    """Tip position and tangent into f (6,) for u (9,); fills J (6, 9). Scratch: R (3, 3)
    the running rotation, frames (6, 6) each joint's axis (3) and origin (3)."""
    for r in range(3):
        for c in range(3):
            R[r, c] = 1.0 if r == c else 0.0
    ox, oy, oz = 0.0, 0.0, 0.0
    for j in range(6):
        frames[j, 0], frames[j, 1], frames[j, 2] = R[0, 2], R[1, 2], R[2, 2]
        frames[j, 3], frames[j, 4], frames[j, 5] = ox, oy, oz
        ct, st = math.cos(u[j]), math.sin(u[j])
        d, a, al = dh[j, 0], dh[j, 1], dh[j, 2]
        ca, sa = math.cos(al), math.sin(al)
        lx, ly, lz = a * ct, a * st, d
        ox += R[0, 0] * lx + R[0, 1] * ly + R[0, 2] * lz
        oy += R[1, 0] * lx + R[1, 1] * ly + R[1, 2] * lz
        oz += R[2, 0] * lx + R[2, 1] * ly + R[2, 2] * lz
        for r in range(3):  # R <- R M, M = [[ct, -st ca, st sa], [st, ct ca, -ct sa], [0, sa, ca]]
            r0, r1, r2 = R[r, 0], R[r, 1], R[r, 2]
            R[r, 0] = r0 * ct + r1 * st
            R[r, 1] = -r0 * st * ca + r1 * ct * ca + r2 * sa
            R[r, 2] = r0 * st * sa - r1 * ct * sa + r2 * ca
    bx, by, bz = ox + R[0, 2] * mount, oy + R[1, 2] * mount, oz + R[2, 2] * mount
    q = _cc_tip(u[6], u[7], u[8], dirs, p_max, coeffs, length)
    for r in range(3):
        f[r] = (bx, by, bz)[r] + R[r, 0] * q[0] + R[r, 1] * q[1] + R[r, 2] * q[2]
        f[3 + r] = R[r, 0] * q[3] + R[r, 1] * q[4] + R[r, 2] * q[5]
    for j in range(6):
        zx, zy, zz = frames[j, 0], frames[j, 1], frames[j, 2]
        rx, ry, rz = f[0] - frames[j, 3], f[1] - frames[j, 4], f[2] - frames[j, 5]
        J[0, j] = zy * rz - zz * ry
        J[1, j] = zz * rx - zx * rz
        J[2, j] = zx * ry - zy * rx
        J[3, j] = zy * f[5] - zz * f[4]
        J[4, j] = zz * f[3] - zx * f[5]
        J[5, j] = zx * f[4] - zy * f[3]
    h = 1e-3 * p_max
    for c in range(3):
        p = [u[6], u[7], u[8]]
        p[c] += h
        qp = _cc_tip(p[0], p[1], p[2], dirs, p_max, coeffs, length)
        p[c] -= 2 * h
        qm = _cc_tip(p[0], p[1], p[2], dirs, p_max, coeffs, length)
        for r in range(3):
            J[r, 6 + c] = (
                R[r, 0] * (qp[0] - qm[0]) + R[r, 1] * (qp[1] - qm[1]) + R[r, 2] * (qp[2] - qm[2])
            ) / (2 * h)
            J[3 + r, 6 + c] = (
                R[r, 0] * (qp[3] - qm[3]) + R[r, 1] * (qp[4] - qm[4]) + R[r, 2] * (qp[5] - qm[5])
            ) / (2 * h)


@njit(cache=True)
def _solve_spd(A, y):
    """Solve A x = y in place (x into y) for a symmetric positive definite A (n, n), which is
    overwritten by its Cholesky factor."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        A[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / A[j, j]
    for i in range(n):  # L z = y
        s = y[i]
        for k in range(i):
            s -= A[i, k] * y[k]
        y[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = z
        s = y[i]
        for k in range(i + 1, n):
            s -= A[k, i] * y[k]
        y[i] = s / A[i, i]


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
    f = np.empty(6)
    R = np.empty((3, 3))
    frames = np.empty((6, 6))
    A = np.empty((6, 6))
    r = np.empty(6)
    u = np.empty(9)
    scale = np.ones(9)
    scale[6:] = p_max
    for s in range(S):
        for c in range(9):
            u[c] = min(max(seeds[s, c], lower[c]), upper[c])
        for _ in range(iterations):
            _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J, f, R, frames)
            for k in range(3):
                r[k] = f[k] - goal[k]
                r[3 + k] = w_dir * (f[3 + k] - goal[3 + k])
            if (
                math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2) < 2e-4
                and math.sqrt(r[3] ** 2 + r[4] ** 2 + r[5] ** 2) < 2e-3 * w_dir
            ):
                break
            for k in range(3, 6):  # J <- weighted and scaled, in place (recomputed next round)
                for c in range(9):
                    J[k, c] *= w_dir
            for k in range(6):
                for c in range(9):
                    J[k, c] *= scale[c]
            for i in range(6):  # A = J J^T + damping I
                for k in range(i + 1):
                    acc = 0.0
                    for c in range(9):
                        acc += J[i, c] * J[k, c]
                    A[i, k] = acc
                    A[k, i] = acc
                A[i, i] += damping
            _solve_spd(A, r)
            for c in range(9):  # dx = -J^T y
                dx = 0.0
                for k in range(6):
                    dx -= J[k, c] * r[k]
                step = min(max(dx, -max_step), max_step)
                u[c] = min(max(u[c] + step * scale[c], lower[c]), upper[c])
        _tip_and_jacobian(u, dh, mount, dirs, p_max, coeffs, length, J, f, R, frames)
        out[s] = u
        res[s, 0] = math.sqrt((f[0] - goal[0]) ** 2 + (f[1] - goal[1]) ** 2 + (f[2] - goal[2]) ** 2)
        dot = f[3] * goal[3] + f[4] * goal[4] + f[5] * goal[5]
        res[s, 1] = math.acos(min(1.0, max(-1.0, dot)))
    return out, res
