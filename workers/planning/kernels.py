"""Compiled (numba) core of the feasibility check: model FK of many configurations, their
backbone samples, and voxel lookups, one configuration per loop iteration, no temporaries.

Everything here takes plain arrays; `workers.planning.checker` builds them from the arm
description and the grid and validates inputs. Units: metres, radians, kPa.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MODE_TUBE, MODE_POINTS, MODE_TIP = 0, 1, 2


@njit(cache=True, fastmath=False)
def _lookup(field, origin, inv_voxel, x, y, z, outside):
    i = math.floor((x - origin[0]) * inv_voxel)
    j = math.floor((y - origin[1]) * inv_voxel)
    k = math.floor((z - origin[2]) * inv_voxel)
    if i < 0 or j < 0 or k < 0 or i >= field.shape[0] or j >= field.shape[1] or k >= field.shape[2]:
        return outside
    return field[i, j, k]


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


@njit(cache=True, fastmath=False)
def _cell(field, i, j, k, outside):
    if i < 0 or j < 0 or k < 0 or i >= field.shape[0] or j >= field.shape[1] or k >= field.shape[2]:
        return outside
    return float(field[i, j, k])


@njit(cache=True, fastmath=False)
def _interp(field, origin, inv_voxel, x, y, z, outside):
    """Trilinear interpolation of the voxel-centre field at (x, y, z): continuous, and at most
    sqrt(3) times as steep as the field, so a margin covers the motion between samples."""
    u = (x - origin[0]) * inv_voxel - 0.5
    v = (y - origin[1]) * inv_voxel - 0.5
    w = (z - origin[2]) * inv_voxel - 0.5
    i, j, k = math.floor(u), math.floor(v), math.floor(w)
    fu, fv, fw = u - i, v - j, w - k
    c00 = _cell(field, i, j, k, outside) * (1 - fu) + _cell(field, i + 1, j, k, outside) * fu
    c10 = (
        _cell(field, i, j + 1, k, outside) * (1 - fu) + _cell(field, i + 1, j + 1, k, outside) * fu
    )
    c01 = (
        _cell(field, i, j, k + 1, outside) * (1 - fu) + _cell(field, i + 1, j, k + 1, outside) * fu
    )
    c11 = (
        _cell(field, i, j + 1, k + 1, outside) * (1 - fu)
        + _cell(field, i + 1, j + 1, k + 1, outside) * fu
    )
    return (c00 * (1 - fv) + c10 * fv) * (1 - fw) + (c01 * (1 - fv) + c11 * fv) * fw


@njit(cache=True, fastmath=False)
def check_batch(
    u,
    dh,
    mount,
    rigid_seg,
    rigid_frac,
    rigid_need,
    group_start,
    group_seg,
    group_frac,
    group_need,
    soft_s,
    soft_need,
    pen_need,
    dirs,
    p_max,
    coeffs,
    clearance,
    soft_clearance,
    origin,
    voxel,
    outside_clearance,
    mode,
    rigid_hits,
    soft_hits,
    soft_pen,
):
    """Count, per configuration u[b] (9,), rigid samples whose clearance is below their need
    (capsule radius + sample half-spacing + half a voxel diagonal) into rigid_hits[b], and soft
    samples whose clearance in `soft_clearance` (the grid with the goal carved out, or the same
    field) is below soft_need into soft_hits[b]. `rigid_seg` (R,) indexes the
    backbone polyline segment (1..7) of each rigid sample and `rigid_frac` (R,) its position
    along it; `soft_s` (S,) are arc lengths (m) along the CC arc. In MODE_TIP only the tip is
    checked (its hit goes to soft_hits, rigid_hits is 0); in MODE_POINTS soft_need is tiny (the
    paper's points-in-occupied-voxels count). soft_pen[b] counts soft backbone samples inside
    blocked voxels (penetration), in every mode. Clearances are whole millimetres (uint8)."""
    inv_voxel = 1.0 / voxel
    n_soft = soft_s.shape[0]
    pts = np.empty((9, 3))  # polyline: base, 6 DH origins, soft base (+1 spare)
    for b in range(u.shape[0]):
        # rigid FK: R, p of each DH frame
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        px, py, pz = 0.0, 0.0, 0.0
        pts[0, 0], pts[0, 1], pts[0, 2] = 0.0, 0.0, 0.0
        for j in range(6):
            ct, st = math.cos(u[b, j]), math.sin(u[b, j])
            d, a, al = dh[j, 0], dh[j, 1], dh[j, 2]
            ca, sa = math.cos(al), math.sin(al)
            # local DH transform columns
            m00, m01, m02, m03 = ct, -st * ca, st * sa, a * ct
            m10, m11, m12, m13 = st, ct * ca, -ct * sa, a * st
            m20, m21, m22, m23 = 0.0, sa, ca, d
            n00 = r00 * m00 + r01 * m10 + r02 * m20
            n01 = r00 * m01 + r01 * m11 + r02 * m21
            n02 = r00 * m02 + r01 * m12 + r02 * m22
            n10 = r10 * m00 + r11 * m10 + r12 * m20
            n11 = r10 * m01 + r11 * m11 + r12 * m21
            n12 = r10 * m02 + r11 * m12 + r12 * m22
            n20 = r20 * m00 + r21 * m10 + r22 * m20
            n21 = r20 * m01 + r21 * m11 + r22 * m21
            n22 = r20 * m02 + r21 * m12 + r22 * m22
            qx = r00 * m03 + r01 * m13 + r02 * m23 + px
            qy = r10 * m03 + r11 * m13 + r12 * m23 + py
            qz = r20 * m03 + r21 * m13 + r22 * m23 + pz
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
                n00,
                n01,
                n02,
                n10,
                n11,
                n12,
                n20,
                n21,
                n22,
            )
            px, py, pz = qx, qy, qz
            pts[j + 1, 0], pts[j + 1, 1], pts[j + 1, 2] = px, py, pz
        # soft base: mount metres along the flange z axis
        bx, by, bz = px + r02 * mount, py + r12 * mount, pz + r22 * mount
        pts[7, 0], pts[7, 1], pts[7, 2] = bx, by, bz
        # CC parameters from pressures
        kappa, cphi, sphi = cc_params(u[b, 6], u[b, 7], u[b, 8], dirs, p_max, coeffs)
        hits = 0
        if mode != MODE_TIP:
            for g in range(group_seg.shape[0]):
                # a chunk of a link whose middle is far enough from everything cannot have a
                # sample below its need (the field's slope is at most sqrt(3)): skip its samples
                s = group_seg[g]
                f = group_frac[g]
                x = pts[s, 0] + f * (pts[s + 1, 0] - pts[s, 0])
                y = pts[s, 1] + f * (pts[s + 1, 1] - pts[s, 1])
                z = pts[s, 2] + f * (pts[s + 1, 2] - pts[s, 2])
                if (
                    _interp(clearance, origin, inv_voxel, x, y, z, outside_clearance)
                    >= group_need[g]
                ):
                    continue
                for i in range(group_start[g], group_start[g + 1]):
                    s = rigid_seg[i]
                    f = rigid_frac[i]
                    x = pts[s, 0] + f * (pts[s + 1, 0] - pts[s, 0])
                    y = pts[s, 1] + f * (pts[s + 1, 1] - pts[s, 1])
                    z = pts[s, 2] + f * (pts[s + 1, 2] - pts[s, 2])
                    if (
                        _interp(clearance, origin, inv_voxel, x, y, z, outside_clearance)
                        < rigid_need[i]
                    ):
                        hits += 1
        rigid_hits[b] = hits
        hits = 0
        pen = 0
        first = n_soft - 1 if mode == MODE_TIP else 0
        for i in range(first, n_soft):
            radial, axial = arc_point(kappa, soft_s[i])
            lx, ly, lz = cphi * radial, sphi * radial, axial
            x = bx + r00 * lx + r01 * ly + r02 * lz
            y = by + r10 * lx + r11 * ly + r12 * lz
            z = bz + r20 * lx + r21 * ly + r22 * lz
            if mode == MODE_POINTS:  # the paper's count: membership of the point's voxel
                if (
                    _lookup(soft_clearance, origin, inv_voxel, x, y, z, outside_clearance)
                    < soft_need
                ):
                    hits += 1
                continue
            c = _interp(soft_clearance, origin, inv_voxel, x, y, z, outside_clearance)
            if c < soft_need:
                hits += 1
            if c < pen_need:  # the backbone itself at (or, with margin, near) a blocked voxel
                pen += 1
        soft_hits[b] = hits
        soft_pen[b] = pen
