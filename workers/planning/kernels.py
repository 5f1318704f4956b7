"""Compiled (numba) core of the feasibility check: model FK of many configurations, their
backbone samples, and voxel lookups, one configuration per loop iteration, no temporaries.

Everything here takes plain arrays; `workers.planning.checker` builds them from the arm
description and the grid and validates inputs. Units: metres, radians, kPa.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hyreach.cc_kernels import cc_params
from hyreach.self_collision import fill_soft, soft_middle, soft_needed
from hyreach.self_collision import rigid_clearance as self_rigid_clearance
from hyreach.self_collision import soft_clearance as self_soft_clearance

MODE_TUBE, MODE_POINTS, MODE_TIP = 0, 1, 2
SELF_SLOPE = math.sqrt(3.0) / 2.0  # field mm of slack per mm of self-clearance above its need


@njit(cache=True, fastmath=False)
def _trilinear(flat, ny, nz, u, v, w, i, j, k):
    """Trilinear blend of the 8 cells from (i, j, k) of a raveled field at cell coordinates
    (u, v, w) (voxel-centre units); the caller has checked the cells exist."""
    fu, fv, fw = u - i, v - j, w - k
    a = (i * ny + j) * nz + k
    sj, si = nz, ny * nz
    c00 = flat[a] + fu * (float(flat[a + si]) - flat[a])
    c10 = flat[a + sj] + fu * (float(flat[a + si + sj]) - flat[a + sj])
    c01 = flat[a + 1] + fu * (float(flat[a + si + 1]) - flat[a + 1])
    c11 = flat[a + sj + 1] + fu * (float(flat[a + si + sj + 1]) - flat[a + sj + 1])
    c0 = c00 + fv * (c10 - c00)
    c1 = c01 + fv * (c11 - c01)
    return c0 + fw * (c1 - c0)


@njit(cache=True, fastmath=False)
def _interp(flat, shape, origin, inv_voxel, x, y, z, outside):
    """Trilinear interpolation at (x, y, z) of a voxel-centre field padded by one cell of
    `outside` on every face (`flat` its C-order ravel, `shape` its padded shape, `origin` the
    padded lower corner): continuous, and at most sqrt(3) times as steep as the field, so a
    margin covers the motion between samples. A point whose 8 cells are not all inside the
    padded block has every cell outside the grid, hence `outside`: one bound test per axis."""
    u = (x - origin[0]) * inv_voxel - 0.5
    v = (y - origin[1]) * inv_voxel - 0.5
    w = (z - origin[2]) * inv_voxel - 0.5
    i, j, k = math.floor(u), math.floor(v), math.floor(w)
    if i < 0 or j < 0 or k < 0 or i + 1 >= shape[0] or j + 1 >= shape[1] or k + 1 >= shape[2]:
        return outside
    return _trilinear(flat, shape[1], shape[2], u, v, w, i, j, k)


@njit(cache=True, fastmath=False)
def _interp_inner(flat, shape, origin, inv_voxel, x, y, z, pad):
    """`_interp` at a point at least `pad` cells inside the grid's faces, else -1: a chunk's
    middle there, and every sample within pad - 2 voxels of it, read only the grid's own cells,
    where the field's slope bound holds (across a face it need not)."""
    u = (x - origin[0]) * inv_voxel - 0.5
    v = (y - origin[1]) * inv_voxel - 0.5
    w = (z - origin[2]) * inv_voxel - 0.5
    i, j, k = math.floor(u), math.floor(v), math.floor(w)
    if (
        i < pad
        or j < pad
        or k < pad
        or i + 1 + pad >= shape[0]
        or j + 1 + pad >= shape[1]
        or k + 1 + pad >= shape[2]
    ):
        return -1.0
    return _trilinear(flat, shape[1], shape[2], u, v, w, i, j, k)


@njit(cache=True, fastmath=False)
def _cell_inner(flat, shape, origin, inv_voxel, x, y, z, pad):
    """The padded field's value in the cell holding (x, y, z) when that cell is at least `pad`
    cells inside the grid's faces, else -1: one read, no blend. Every trilinear corner of a
    point within h m of (x, y, z) is within h + 3 half voxel diagonals of that cell's centre,
    and the field (whole millimetres rounded down of a 1-Lipschitz clearance) is more than its
    value there less that distance less 1 mm, for h up to (pad - 2) voxels."""
    i = math.floor((x - origin[0]) * inv_voxel)
    j = math.floor((y - origin[1]) * inv_voxel)
    k = math.floor((z - origin[2]) * inv_voxel)
    if (
        i < pad
        or j < pad
        or k < pad
        or i + pad >= shape[0]
        or j + pad >= shape[1]
        or k + pad >= shape[2]
    ):
        return -1.0
    return float(flat[(i * shape[1] + j) * shape[2] + k])


@njit(cache=True, fastmath=False)
def _lookup(flat, shape, origin, inv_voxel, x, y, z, outside):
    """The padded field's value in the voxel holding (x, y, z), `outside` beyond the grid."""
    i = math.floor((x - origin[0]) * inv_voxel)
    j = math.floor((y - origin[1]) * inv_voxel)
    k = math.floor((z - origin[2]) * inv_voxel)
    if i < 1 or j < 1 or k < 1 or i >= shape[0] - 1 or j >= shape[1] - 1 or k >= shape[2] - 1:
        return outside
    return float(flat[(i * shape[1] + j) * shape[2] + k])


@njit(cache=True, fastmath=False)
def field_at(flat, shape, origin, inv_voxel, pts, outside, lookup, out):
    """The padded field (see `_interp`) at points pts (N, 3) into out (N,): trilinear as the
    soft samples read it, or with `lookup` the value of the voxel holding each point (MODE_POINTS
    reads it so)."""
    for n in range(pts.shape[0]):
        x, y, z = pts[n, 0], pts[n, 1], pts[n, 2]
        if lookup:
            out[n] = _lookup(flat, shape, origin, inv_voxel, x, y, z, outside)
        else:
            out[n] = _interp(flat, shape, origin, inv_voxel, x, y, z, outside)


# Without numba's reference counting: this function allocates nothing, and counting the
# references of its array arguments at every call costs more than the whole tip-only check.
@njit(cache=True, fastmath=False, _nrt=False)  # type: ignore[call-overload]
def _check_config(ub, pts, model, mode, stop, want_slack):
    """(rigid hits, soft hits, soft samples inside blocked voxels, slack mm, self-collision
    0/1) of one configuration ub (9,); `pts` (9 + n, 3) is scratch (n: the self-collision
    model's soft chords), `model` the tuple `check_batch` documents.

    The slack (computed when `want_slack`, meaningful when the configuration is feasible) is a
    lower bound, in field millimetres, of how far every constraint is from being violated: the
    least clearance above need over the rigid samples, over the soft samples not in contact
    (against the contact need) and over all soft samples (against the penetration need); in
    MODE_TIP the tip's alone. A chunk skipped whole contributes its middle's clearance minus
    the chunk's need. The self-clearance c (m) above its need contributes
    sqrt(3) / 2 (c - need) 1000: a motion that moves no point farther than D changes c by at
    most 2 D, and the self need carries 2 / sqrt(3) times the margin less 1 mm, so that slack
    certifies the same D as the field's. A feasible configuration has slack >= 0.

    Self-collision (when the model's self part is enabled) is checked last, and only while the
    verdict is open: a configuration self-collides when its least self-clearance is below the
    self need."""
    (
        dh,
        cos_alpha,
        sin_alpha,
        mount,
        rigid_seg,
        rigid_frac,
        rigid_need,
        group_start,
        group_seg,
        group_frac,
        group_need,
        soft_ds,
        n_soft,
        soft_group_start,
        soft_group_need,
        group_pad,
        soft_need,
        pen_need,
        dirs,
        p_max,
        coeffs,
        clearance,
        soft_clearance,
        shape,
        origin,
        voxel,
        outside,
        self_model,
    ) = model
    inv_voxel = 1.0 / voxel
    slack = 1e9
    # rigid FK: R, p of each DH frame
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    pts[0, 0], pts[0, 1], pts[0, 2] = 0.0, 0.0, 0.0
    for j in range(6):
        ct, st = math.cos(ub[j]), math.sin(ub[j])
        d, a = dh[j, 0], dh[j, 1]
        ca, sa = cos_alpha[j], sin_alpha[j]
        # local DH transform columns (its bottom row is 0, sa, ca, d)
        m00, m01, m02, m03 = ct, -st * ca, st * sa, a * ct
        m10, m11, m12, m13 = st, ct * ca, -ct * sa, a * st
        n00 = r00 * m00 + r01 * m10
        n01 = r00 * m01 + r01 * m11 + r02 * sa
        n02 = r00 * m02 + r01 * m12 + r02 * ca
        n10 = r10 * m00 + r11 * m10
        n11 = r10 * m01 + r11 * m11 + r12 * sa
        n12 = r10 * m02 + r11 * m12 + r12 * ca
        n20 = r20 * m00 + r21 * m10
        n21 = r20 * m01 + r21 * m11 + r22 * sa
        n22 = r20 * m02 + r21 * m12 + r22 * ca
        px = r00 * m03 + r01 * m13 + r02 * d + px
        py = r10 * m03 + r11 * m13 + r12 * d + py
        pz = r20 * m03 + r21 * m13 + r22 * d + pz
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
        pts[j + 1, 0], pts[j + 1, 1], pts[j + 1, 2] = px, py, pz
    # soft base: mount metres along the flange z axis
    bx, by, bz = px + r02 * mount, py + r12 * mount, pz + r22 * mount
    pts[7, 0], pts[7, 1], pts[7, 2] = bx, by, bz
    rigid = 0
    if mode != MODE_TIP:
        for g in range(group_seg.shape[0]):
            # a chunk of a link whose middle's cell is far enough from everything cannot have a
            # sample below its need (`_cell_inner`): skip its samples
            s = group_seg[g]
            f = group_frac[g]
            x = pts[s, 0] + f * (pts[s + 1, 0] - pts[s, 0])
            y = pts[s, 1] + f * (pts[s + 1, 1] - pts[s, 1])
            z = pts[s, 2] + f * (pts[s + 1, 2] - pts[s, 2])
            c = _cell_inner(clearance, shape, origin, inv_voxel, x, y, z, group_pad)
            if c >= group_need[g]:
                slack = min(slack, c - group_need[g])
                continue
            for i in range(group_start[g], group_start[g + 1]):
                s = rigid_seg[i]
                f = rigid_frac[i]
                x = pts[s, 0] + f * (pts[s + 1, 0] - pts[s, 0])
                y = pts[s, 1] + f * (pts[s + 1, 1] - pts[s, 1])
                z = pts[s, 2] + f * (pts[s + 1, 2] - pts[s, 2])
                c = _interp(clearance, shape, origin, inv_voxel, x, y, z, outside) - rigid_need[i]
                slack = min(slack, c)
                if c < 0.0:
                    rigid += 1
                    if stop >= 0:
                        break
            if stop >= 0 and rigid > 0:
                break
        if stop >= 0 and rigid > 0:
            return rigid, 0, 0, slack, 0
    # CC shape from the pressures: bending plane (cphi, sphi), curvature kappa (1/m). The
    # point at arc length s has half-angle h = kappa s / 2, radial offset 2 sin^2 h / kappa and
    # axial 2 sin h cos h / kappa. Sample i (s = (i + 1) soft_ds) has h = 2 (i + 1) q and a
    # chunk's middle an odd or even multiple of q = kappa soft_ds / 4, so one sine and cosine
    # give them all, by rotation: (ch, sh) is (cos h, sin h) at the chunk's first sample
    kappa, cphi, sphi = cc_params(ub[6], ub[7], ub[8], dirs, p_max, coeffs)
    straight = abs(kappa) < 1e-9
    q = 0.25 * kappa * soft_ds
    cq, sq = math.cos(q), math.sin(q)
    cd, sd = cq * cq - sq * sq, 2.0 * sq * cq  # rotation by 2 q: one sample on
    ch, sh = cd, sd
    hits = 0
    pen = 0
    for g in range(soft_group_start.shape[0] - 1):
        first, last = soft_group_start[g], soft_group_start[g + 1]
        if mode == MODE_TIP:
            if last < n_soft:
                continue
            first = n_soft - 1
            h = 0.5 * kappa * n_soft * soft_ds
            ch, sh = math.cos(h), math.sin(h)
        elif last - first > 1:  # the chunk's middle: clear enough, and none of it touches
            cm, sm = ch, sh
            for _ in range(last - first - 1):  # h + (last - first - 1) q
                cm, sm = cm * cq - sm * sq, sm * cq + cm * sq
            if straight:
                s_mid = 0.5 * (first + last + 1) * soft_ds
                radial, axial = 0.5 * kappa * s_mid * s_mid, s_mid
            else:
                radial, axial = 2.0 * sm * sm / kappa, 2.0 * sm * cm / kappa
            lx, ly = cphi * radial, sphi * radial
            x = bx + r00 * lx + r01 * ly + r02 * axial
            y = by + r10 * lx + r11 * ly + r12 * axial
            z = bz + r20 * lx + r21 * ly + r22 * axial
            c = _interp_inner(soft_clearance, shape, origin, inv_voxel, x, y, z, group_pad)
            if c >= soft_group_need[g]:
                slack = min(slack, c - soft_group_need[g])
                for _ in range(last - first + 1):  # on to the next chunk's first sample
                    cm, sm = cm * cq - sm * sq, sm * cq + cm * sq
                ch, sh = cm, sm
                continue
        for i in range(first, last):
            if straight:
                radial, axial = 0.5 * kappa * ((i + 1) * soft_ds) ** 2, (i + 1) * soft_ds
            else:
                radial, axial = 2.0 * sh * sh / kappa, 2.0 * sh * ch / kappa
            ch, sh = ch * cd - sh * sd, sh * cd + ch * sd
            lx, ly = cphi * radial, sphi * radial
            x = bx + r00 * lx + r01 * ly + r02 * axial
            y = by + r10 * lx + r11 * ly + r12 * axial
            z = bz + r20 * lx + r21 * ly + r22 * axial
            if mode == MODE_POINTS:  # the paper's count: membership of the point's voxel
                if _lookup(soft_clearance, shape, origin, inv_voxel, x, y, z, outside) < soft_need:
                    hits += 1
                continue
            c = _interp(soft_clearance, shape, origin, inv_voxel, x, y, z, outside)
            if c < soft_need:
                hits += 1
            elif want_slack:
                slack = min(slack, c - soft_need)
            if c < pen_need:  # the backbone itself at (or, with margin, near) a blocked voxel
                pen += 1
            if want_slack and mode != MODE_TIP:
                slack = min(slack, c - pen_need)
        if stop >= 0 and (hits > stop or (pen > 0 and mode == MODE_TUBE)):
            break
    self_hit = 0
    decided = stop >= 0 and (hits > stop or (pen > 0 and mode == MODE_TUBE))
    if self_model[7] and not decided:
        need = self_model[6]
        length = n_soft * soft_ds
        cap = need
        if want_slack and slack > 0.0:
            cap = need + slack / SELF_SLOPE / 1000.0
        best, _, _ = self_rigid_clearance(pts, self_model, cap, need)
        if best >= need:
            mx, my, mz = soft_middle(
                r00, r01, r02, r10, r11, r12, r20, r21, r22, bx, by, bz, kappa, cphi, sphi, length
            )
            if soft_needed(pts, self_model, mx, my, mz, best):
                n_chords = self_model[4].shape[1] - 1
                fill_soft(
                    pts,
                    n_chords,
                    r00,
                    r01,
                    r02,
                    r10,
                    r11,
                    r12,
                    r20,
                    r21,
                    r22,
                    bx,
                    by,
                    bz,
                    kappa,
                    cphi,
                    sphi,
                    length,
                )
                best, _, _ = self_soft_clearance(pts, self_model, best, -1, -1, need)
        if best < need:
            self_hit = 1
        if want_slack:
            slack = min(slack, SELF_SLOPE * (best - need) * 1000.0)
    return rigid, hits, pen, slack, self_hit


@njit(cache=True, fastmath=False)
def _scratch(model):
    """Scratch polyline (9 + n, 3): base, 6 DH origins, soft base, the n soft chord ends of the
    self-collision model (+1 spare)."""
    return np.empty((9 + model[27][4].shape[1], 3))


@njit(cache=True, fastmath=False)
def check_batch(u, model, mode, stop, rigid_hits, soft_hits, soft_pen, self_hits):
    """Count, per configuration u[b] (9,), rigid samples whose clearance is below their need
    (capsule radius + sample half-spacing + half a voxel diagonal) into rigid_hits[b], and soft
    samples whose clearance in the soft field (the grid with the goal carved out, or the same
    field) is below soft_need into soft_hits[b].

    `model` is the tuple (dh (6, 3) d/a/alpha, cos alpha (6,), sin alpha (6,), mount m,
    rigid_seg (R,), rigid_frac (R,), rigid_need (R,) mm, group_start (G+1,), group_seg (G,),
    group_frac (G,), group_need (G,) mm, soft_ds m, n_soft, soft_group_start, soft_group_need
    mm, group_pad cells, soft_need mm, pen_need mm, chamber dirs (3, 2), p_max kPa, curvature
    coeffs, rigid field, soft field, padded shape (3,), padded origin (3,) m, voxel m, outside
    mm, self model). `rigid_seg` indexes the backbone polyline segment (1..7) of each rigid
    sample and `rigid_frac` its position along it; soft sample i (0..n_soft-1) lies at arc length
    (i + 1) soft_ds along the CC arc. Both are checked in chunks skipped whole when the chunk's
    middle has at least the chunk's need (a middle nearer than group_pad cells to a face never
    is). In MODE_TIP only the tip is checked (its hit goes to soft_hits, rigid_hits is 0); in
    MODE_POINTS soft_need is tiny (the paper's points-in-occupied-voxels count). soft_pen[b]
    counts soft backbone samples inside blocked voxels (penetration), except in MODE_POINTS.
    Fields are whole millimetres (uint8), raveled and padded (see `_interp`). The self model is
    `hyreach.self_collision.SelfCollision.kernel_model` followed by the self need (m) and
    whether self-collision is checked; self_hits[b] is 1 where configuration b self-collides
    (checked only while the verdict is open when stop >= 0, else 0).

    stop < 0 counts exactly. stop >= 0 only decides feasibility (the rigid links strict, at most
    `stop` soft contacts, in MODE_TUBE no penetration): counting ends at the first rigid hit
    (the soft counts are then left 0) or once the soft counts decide, so counts are lower bounds
    but rigid_hits == 0, soft_hits <= stop, soft_pen == 0 and self_hits == 0 hold exactly when
    they hold for the exact counts."""
    pts = _scratch(model)
    for b in range(u.shape[0]):
        r, h, p, _, c = _check_config(u[b], pts, model, mode, stop, False)
        rigid_hits[b], soft_hits[b], soft_pen[b], self_hits[b] = r, h, p, c


@njit(cache=True, fastmath=False, _nrt=False)  # type: ignore[call-overload]
def _check_at(a, b, t, ub, pts, model, mode, stop, want_slack):
    """Whether the configuration a + t (b - a) (into ub (9,)) passes the feasibility verdict
    (`stop` as in `check_batch`), and its slack mm (`_check_config`)."""
    for j in range(9):
        ub[j] = a[j] + t * (b[j] - a[j])
    r, h, p, slack, c = _check_config(ub, pts, model, mode, stop, want_slack)
    if mode == MODE_TIP:
        return h == 0 and c == 0, slack
    return r == 0 and h <= stop and (p == 0 or mode != MODE_TUBE) and c == 0, slack


@njit(cache=True, fastmath=False)
def check_edges(starts, ends, model, mode, stop, n_min, per_unit, margin_mm, ok, checked):
    """Feasibility of straight edges starts[e] -> ends[e] (E, 9), `stop` as in `check_batch`
    (>= 0: the soft contacts allowed; self-collision refuses a configuration too). ok[e] is
    set, checked[e] counts the configurations looked at.

    margin_mm > 1 (the needs include a motion margin of that many mm) certifies the whole edge
    by conservative advancement: a feasible configuration with slack S (mm, `_check_config`)
    stays feasible under the needs without the margin for any motion that moves no backbone
    point farther than D = (S + margin_mm - 1) / (sqrt(3) 1000) m (the field is at most sqrt(3)
    times as steep as distance; 1 mm for its rounding down). Along the edge no point moves
    farther than B = sum_j |du_j| per_unit[j] m per unit of edge parameter, so two checked
    configurations t_a < t_b cover the edge between them when (t_b - t_a) B <= D_a + D_b. The
    ends are checked, then the edge is walked from both ends alternately, each new
    configuration (D + D_min) / B beyond the last on its side (D_min, that of slack 0, is what
    any feasible configuration has), until the two sides cover each other. Without a margin,
    n_min[e] evenly spaced configurations are checked, ends first, then by bisection. Either
    way the first infeasible configuration ends the edge."""
    pts = _scratch(model)
    ub = np.empty(9)
    root3k = math.sqrt(3.0) * 1000.0
    d_min = (margin_mm - 1.0) / root3k
    for e in range(starts.shape[0]):
        a, b = starts[e], ends[e]
        if margin_mm > 1.0:
            bound = 0.0
            for j in range(9):
                bound += abs(b[j] - a[j]) * per_unit[j]
            t_lo, t_hi = 0.0, 1.0
            good, s_lo = _check_at(a, b, 0.0, ub, pts, model, mode, stop, True)
            n = 1
            d_lo = (s_lo + margin_mm - 1.0) / root3k
            d_hi = 0.0
            if good and bound > 0.0:
                good, s_hi = _check_at(a, b, 1.0, ub, pts, model, mode, stop, True)
                n += 1
                d_hi = (s_hi + margin_mm - 1.0) / root3k
            low_side = True
            while good and (t_hi - t_lo) * bound > d_lo + d_hi:
                t = t_lo + (d_lo + d_min) / bound if low_side else t_hi - (d_hi + d_min) / bound
                good, sl = _check_at(a, b, t, ub, pts, model, mode, stop, True)
                n += 1
                d = (sl + margin_mm - 1.0) / root3k
                if low_side:
                    t_lo, d_lo = t, d
                else:
                    t_hi, d_hi = t, d
                low_side = not low_side
        else:
            m = max(2, n_min[e])
            good, _ = _check_at(a, b, 0.0, ub, pts, model, mode, stop, False)
            n = 1
            if good:
                good, _ = _check_at(a, b, 1.0, ub, pts, model, mode, stop, False)
                n += 1
            level = 1  # then the odd multiples of each power-of-two stride, halving
            while level * 2 < m:
                level *= 2
            while good and level >= 1:
                for k in range(level, m - 1, 2 * level):
                    good, _ = _check_at(a, b, k / (m - 1), ub, pts, model, mode, stop, False)
                    n += 1
                    if not good:
                        break
                level //= 2
        ok[e] = good
        checked[e] = n
