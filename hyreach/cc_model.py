"""The constant-curvature (CC) model of the B3 soft segment.

Chamber i sits in direction u_i (soft base frame, xy plane). Pressurising it lengthens that side,
so the segment bends away from it: the bending direction is phi = angle of -sum_i p_i u_i, and
the curvature kappa grows with the net bending pressure m = |sum_i p_i u_i| / p_max through the
calibrated polynomial of `SoftSegmentSpec`. Equal pressures cancel (the axial elongation they
would cause on hardware is not modelled).

The CC transform used here is the standard torsion-free one, T = Rz(phi) Ry(kappa s) Rz(-phi)
with the arc's position p = [cos(phi) (1 - cos(kappa s)) / kappa, sin(phi) (...), sin(kappa s) /
kappa]. The paper's Eq. 1 writes sin(phi) sin(kappa l) in its (2, 1) entry where a proper
rotation needs sin(phi) cos(kappa l); that typo is not reproduced. The trigonometric ratios are
evaluated with sinc so that kappa -> 0 gives the straight segment without division by zero.
"""

from __future__ import annotations

import numpy as np

from hyreach.arm_description import N_CHAMBERS, SoftSegmentSpec
from hyreach.se3 import Array


def net_bending(pressures: Array, soft: SoftSegmentSpec) -> tuple[Array, Array]:
    """Dimensionless net bending pressure m (B,) and bending direction phi (B,) rad for chamber
    pressures (B, 3) kPa."""
    p = np.asarray(pressures, dtype=float)
    if p.ndim != 2 or p.shape[1] != N_CHAMBERS:
        raise ValueError(f"pressures must have shape (B, {N_CHAMBERS}), got {p.shape}")
    b = (p @ soft.chamber_dirs) / soft.pressure_max
    m = np.linalg.norm(b, axis=1)
    phi = np.where(m > 1e-12, np.arctan2(-b[:, 1], -b[:, 0]), 0.0)
    return m, phi


def curvature_from_net(m: Array, coeffs: tuple[float, ...] | Array) -> Array:
    """kappa (1/m) = sum_k coeffs[k] m**(k+1) for net bending pressure m (dimensionless)."""
    m = np.asarray(m, dtype=float)
    out = np.zeros_like(m)
    for k, c in enumerate(coeffs):
        out = out + c * m ** (k + 1)
    return out


def pressures_to_cc(pressures: Array, soft: SoftSegmentSpec) -> tuple[Array, Array]:
    """(kappa (B,) 1/m, phi (B,) rad) for chamber pressures (B, 3) kPa."""
    m, phi = net_bending(pressures, soft)
    return curvature_from_net(m, soft.curvature_coeffs), phi


def cc_to_pressures(kappa: Array, phi: Array, soft: SoftSegmentSpec) -> Array:
    """Minimal-effort chamber pressures (B, 3) kPa producing (kappa, phi): the net bending vector
    is split over the two chambers that bracket the direction opposite to phi. Inverts the
    calibrated polynomial by bisection; kappa beyond the segment's reach saturates at p_max."""
    kappa = np.atleast_1d(np.asarray(kappa, dtype=float))
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    lo, hi = np.zeros_like(kappa), np.full_like(kappa, 1.0)
    for _ in range(50):
        mid = (lo + hi) / 2
        below = curvature_from_net(mid, soft.curvature_coeffs) < kappa
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    m = (lo + hi) / 2
    target = -m[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)  # sum_i p_i u_i / p_max
    # Non-negative least squares over 3 chambers: try each pair, keep the non-negative one.
    U = soft.chamber_dirs
    best = np.zeros((kappa.shape[0], N_CHAMBERS))
    for i in range(N_CHAMBERS):
        j = (i + 1) % N_CHAMBERS
        A = np.stack([U[i], U[j]], axis=1)  # (2, 2)
        x = np.linalg.solve(A, target.T).T  # (B, 2)
        ok = (x >= -1e-12).all(axis=1)
        best[ok, i] = x[ok, 0]
        best[ok, j] = x[ok, 1]
    return np.clip(best, 0.0, 1.0) * soft.pressure_max


def cc_transform(kappa: Array, phi: Array, s: Array) -> Array:
    """Pose of the backbone at arc length s (m) relative to the soft base frame, for curvature
    kappa (1/m) and bending direction phi (rad). Inputs broadcast together; returns
    (*broadcast_shape, 4, 4)."""
    kappa, phi, s = np.broadcast_arrays(
        np.asarray(kappa, float), np.asarray(phi, float), np.asarray(s, float)
    )
    theta = kappa * s
    c, sn = np.cos(theta), np.sin(theta)
    C, S = np.cos(phi), np.sin(phi)
    # (1 - cos(theta)) / kappa = s sin(theta/2) sinc(theta/2); sin(theta)/kappa = s sinc(theta)
    half = theta / 2
    radial = s * np.sin(half) * np.sinc(half / np.pi)
    axial = s * np.sinc(theta / np.pi)
    T = np.zeros((*theta.shape, 4, 4))
    T[..., 0, 0] = C * C * c + S * S
    T[..., 0, 1] = C * S * (c - 1)
    T[..., 0, 2] = C * sn
    T[..., 1, 0] = C * S * (c - 1)
    T[..., 1, 1] = S * S * c + C * C
    T[..., 1, 2] = S * sn
    T[..., 2, 0] = -C * sn
    T[..., 2, 1] = -S * sn
    T[..., 2, 2] = c
    T[..., 0, 3] = C * radial
    T[..., 1, 3] = S * radial
    T[..., 2, 3] = axial
    T[..., 3, 3] = 1.0
    return T


def cc_from_tip_position(p_base_tip: Array) -> tuple[Array, Array]:
    """Invert the CC arc from tip positions (B, 3) in the soft base frame: (kappa (B,), phi (B,)).
    kappa = 2 r / (r^2 + z^2) with r the radial distance; used to calibrate against a real or
    simulated segment whose tip position is measured."""
    p = np.asarray(p_base_tip, dtype=float)
    r = np.hypot(p[:, 0], p[:, 1])
    kappa = 2 * r / (r**2 + p[:, 2] ** 2)
    phi = np.where(r > 1e-9, np.arctan2(p[:, 1], p[:, 0]), 0.0)
    return kappa, phi
