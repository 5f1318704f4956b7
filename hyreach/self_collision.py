"""Self-collision of the hybrid arm: rigid link against rigid link and the soft segment against
the rigid arm, all as capsules, batched and compiled.

The bodies form one polyline of 8 + n points (world metres); capsule c runs from point c to
point c + 1:

- capsules 0..6 are the rigid backbone polyline (`hyreach.backbone.rigid_polyline`). In order:
  the base column (base -> DH frame 1), the upper arm, the forearm, wrists 1 to 3 (DH links
  2..6) and the mount (flange -> soft base). Their radii are the backbone's
  (`RigidArmSpec.link_radii`);
- capsules 7..6+n are `n` chords of the soft segment's constant-curvature arc, with points at
  arc lengths k L / n (k = 0..n). Each has the segment's radius plus the sagitta
  kappa_max (L / n)^2 / 8, the most a chord strays from its arc (kappa_max is the largest
  curvature over the pressure range: 0.8 mm for 10 chords of the B3 segment). So for pressures
  within 0..pressure_max the capsules cover the tube.

Every pair is checked except four kinds (`SelfCollision.excluded` says which rule dropped each
pair):

1. "adjacent": neighbours in the chain. They share a joint point and always touch.
2. "soft-soft": soft against soft. The CC arc bends in one plane by at most kappa_max L
   (about 3.2 rad), so it is a circle arc that cannot come back onto itself. Its chords overlap
   only their neighbours along it, and that is bending, not a collision.
3. "home": pairs whose capsules overlap at the home configuration (`HOME`, the scenes' resting
   pose). The arm rests there without touching itself, so an overlap there means the capsule
   model is coarser than the arm. For the UR5e and B3 these pairs are the first two soft chords
   against wrist 3, and the second and third against the mount. No joint moves those parts
   relative to each other, and the segment leaves the flange along its axis, so they overlap
   however it bends.
4. "apart": pairs that the joint structure keeps apart. Capsule a is fixed in a DH frame, and
   so is capsule b; soft chords also move with the pressures. So only the joints between those
   frames move b relative to a. The last of them is left out when its axis carries b (it just
   spins b in place), and so is the bending plane when a lies on the segment's base axis.
   Where at most two such degrees of freedom remain, they are sampled: each joint over a full
   turn (or its range, where that is less), the curvature over its range, the plane all round.
   A pair is dropped when its least sampled clearance is more than 1 mm above the most a
   clearance can change between samples. That is twice the displacement bound: the chain
   length from each joint's origin to b's far end times half the step, s^2 times half the
   curvature step and s times half the plane's step, s the arc length at b's end. Examples:
   wrist 2 against the mount (a constant 19.6 mm apart), wrist 1 against wrist 3 (at least
   9.7 mm), the forearm against wrist 2 (at least 38 mm).

A pair's clearance is the distance between its two segments less both radii (m). A
configuration self-collides when its least clearance over the checked pairs is below `margin`
(0 by default). For the planner's edge certificate, a motion that moves no backbone point
farther than D changes every clearance by at most 2 D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from hyreach.arm_description import N_ACTUATIONS, N_JOINTS, ArmDescription
from hyreach.cc_kernels import arc_point, cc_params
from hyreach.cc_model import cc_to_pressures, curvature_from_net
from hyreach.rigid_fk import rigid_fk
from hyreach.se3 import Array

HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)  # rad x6, kPa x3
N_SOFT_CAPSULES = 10  # chords of the soft arc (2 cm each on the B3 segment)
N_RIGID_CAPSULES = N_JOINTS + 1  # the 7 rigid polyline segments
RIGID_NAMES = ("base", "upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3", "mount")
APART_SLACK = 0.001  # m: rule 4's least sampled clearance beyond the sampling bound
SAMPLES_1D, SAMPLES_2D = 4000, 400  # samples per degree of freedom (rule 4)
# allocation-free kernels, compiled without numba's reference counting (as `workers.planning
# .kernels._check_config`, which calls them): they take arrays and return scalars
_NO_NRT: dict[str, Any] = {"cache": True, "fastmath": False, "_nrt": False}


@njit(**_NO_NRT)
def segment_distance(P, a, b):
    """Distance (m) between the segments P[a] -> P[a + 1] and P[b] -> P[b + 1] of points
    P (N, 3): the closest points of the two segments (Ericson, Real-Time Collision Detection,
    5.1.9), clamped into both."""
    d1x, d1y, d1z = P[a + 1, 0] - P[a, 0], P[a + 1, 1] - P[a, 1], P[a + 1, 2] - P[a, 2]
    d2x, d2y, d2z = P[b + 1, 0] - P[b, 0], P[b + 1, 1] - P[b, 1], P[b + 1, 2] - P[b, 2]
    rx, ry, rz = P[a, 0] - P[b, 0], P[a, 1] - P[b, 1], P[a, 2] - P[b, 2]
    aa = d1x * d1x + d1y * d1y + d1z * d1z
    ee = d2x * d2x + d2y * d2y + d2z * d2z
    ff = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    if aa <= eps and ee <= eps:
        s, t = 0.0, 0.0
    elif aa <= eps:
        s, t = 0.0, min(max(ff / ee, 0.0), 1.0)
    else:
        cc = d1x * rx + d1y * ry + d1z * rz
        if ee <= eps:
            s, t = min(max(-cc / aa, 0.0), 1.0), 0.0
        else:
            bb = d1x * d2x + d1y * d2y + d1z * d2z
            denom = aa * ee - bb * bb
            s = min(max((bb * ff - cc * ee) / denom, 0.0), 1.0) if denom > 1e-12 * aa * ee else 0.0
            t = (bb * s + ff) / ee
            if t < 0.0:
                s, t = min(max(-cc / aa, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((bb - cc) / aa, 0.0), 1.0), 1.0
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(**_NO_NRT)
def _far(P, a, b, radii, half, cap):
    """Whether capsules a and b are at least `cap` m clear by their midpoints alone: the
    midpoints' distance less both half lengths (upper bounds in `half`) and radii."""
    dx = P[a, 0] + P[a + 1, 0] - P[b, 0] - P[b + 1, 0]
    dy = P[a, 1] + P[a + 1, 1] - P[b, 1] - P[b + 1, 1]
    dz = P[a, 2] + P[a + 1, 2] - P[b, 2] - P[b + 1, 2]
    reach = cap + half[a] + half[b] + radii[a] + radii[b]
    return reach <= 0.0 or 0.25 * (dx * dx + dy * dy + dz * dz) >= reach * reach


@njit(**_NO_NRT)
def rigid_clearance(P, model, cap, stop_below):
    """(least clearance m, capsule a, capsule b) over the checked rigid-rigid pairs of the
    polyline P (N, 3). `model` is `SelfCollision.kernel_model`. A pair the midpoint bound shows
    `cap` clear is skipped: the value is exact when below `cap`, else `cap` (a lower bound)
    with a = b = -1. The search ends once a pair is below `stop_below` (-inf: never)."""
    radii, half, pair_a, pair_b = model[0], model[1], model[2], model[3]
    best, ba, bb = cap, -1, -1
    for k in range(pair_a.shape[0]):
        a, b = pair_a[k], pair_b[k]
        if _far(P, a, b, radii, half, best):
            continue
        c = segment_distance(P, a, b) - radii[a] - radii[b]
        if c < best:
            best, ba, bb = c, a, b
            if best < stop_below:
                break
    return best, ba, bb


@njit(**_NO_NRT)
def soft_needed(P, model, mx, my, mz, cap):
    """Whether some rigid capsule with checked soft pairs is within `cap` m of the ball that
    holds the whole soft segment: centre (mx, my, mz), the arc's point at half its length, and
    radius half the arc length (no point of the arc, nor of its chords, is farther along it)."""
    radii, half, mask, reach = model[0], model[1], model[4], model[5]
    rs = radii[N_RIGID_CAPSULES]
    last = mask.shape[1] - 1
    for a in range(N_RIGID_CAPSULES):
        if not mask[a, last]:
            continue
        dx = 0.5 * (P[a, 0] + P[a + 1, 0]) - mx
        dy = 0.5 * (P[a, 1] + P[a + 1, 1]) - my
        dz = 0.5 * (P[a, 2] + P[a + 1, 2]) - mz
        r = cap + half[a] + radii[a] + reach + rs
        if r > 0.0 and dx * dx + dy * dy + dz * dz < r * r:
            return True
    return False


@njit(**_NO_NRT)
def soft_clearance(P, model, best, ba, bb, stop_below):
    """`rigid_clearance` continued over the checked rigid-soft pairs, from its result (best,
    ba, bb); the soft chord points P[8 : 8 + n] must be filled."""
    radii, half, mask = model[0], model[1], model[4]
    n = mask.shape[1] - 1
    for a in range(N_RIGID_CAPSULES):
        if not mask[a, n]:
            continue
        for k in range(n):
            if not mask[a, k]:
                continue
            b = N_RIGID_CAPSULES + k
            if _far(P, a, b, radii, half, best):
                continue
            c = segment_distance(P, a, b) - radii[a] - radii[b]
            if c < best:
                best, ba, bb = c, a, b
                if best < stop_below:
                    return best, ba, bb
    return best, ba, bb


@njit(**_NO_NRT)
def fill_soft(
    P, n, r00, r01, r02, r10, r11, r12, r20, r21, r22, bx, by, bz, kappa, cphi, sphi, length
):
    """Write the soft chord ends at arc lengths k length / n (k = 1..n) into P[7 + k], world
    metres, for the soft base at (bx, by, bz) with rotation r00..r22 and the CC shape (kappa
    1/m, bending plane cos phi, sin phi). One sine and cosine: the half angle of chord
    end k is k times that of the first, so the ends come by rotation."""
    ds = length / n
    h = 0.5 * kappa * ds
    cd, sd = math.cos(h), math.sin(h)
    ch, sh = cd, sd
    straight = abs(kappa) < 1e-9
    for k in range(1, n + 1):
        if straight:
            s = k * ds
            radial, axial = 0.5 * kappa * s * s, s
        else:
            radial, axial = 2.0 * sh * sh / kappa, 2.0 * sh * ch / kappa
        ch, sh = ch * cd - sh * sd, sh * cd + ch * sd
        lx, ly = cphi * radial, sphi * radial
        P[7 + k, 0] = bx + r00 * lx + r01 * ly + r02 * axial
        P[7 + k, 1] = by + r10 * lx + r11 * ly + r12 * axial
        P[7 + k, 2] = bz + r20 * lx + r21 * ly + r22 * axial


@njit(**_NO_NRT)
def soft_middle(r00, r01, r02, r10, r11, r12, r20, r21, r22, bx, by, bz, kappa, cphi, sphi, length):
    """World point (3 floats, m) of the CC arc at half its length (see `fill_soft`)."""
    radial, axial = arc_point(kappa, 0.5 * length)
    lx, ly = cphi * radial, sphi * radial
    return (
        bx + r00 * lx + r01 * ly + r02 * axial,
        by + r10 * lx + r11 * ly + r12 * axial,
        bz + r20 * lx + r21 * ly + r22 * axial,
    )


@njit(**_NO_NRT)
def fill_rigid(ub, arm, P, r):
    """Write the rigid polyline of configuration ub (9,) into P[0:8] (world m) and the flange
    rotation into r (9,) (row-major); `arm` is `SelfCollision.arm_model`."""
    dh, cos_alpha, sin_alpha, mount = arm[0], arm[1], arm[2], arm[3]
    r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8] = (
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
    )
    px, py, pz = 0.0, 0.0, 0.0
    P[0, 0], P[0, 1], P[0, 2] = 0.0, 0.0, 0.0
    for j in range(6):
        ct, st = math.cos(ub[j]), math.sin(ub[j])
        d, a = dh[j, 0], dh[j, 1]
        ca, sa = cos_alpha[j], sin_alpha[j]
        m00, m01, m02, m03 = ct, -st * ca, st * sa, a * ct
        m10, m11, m12, m13 = st, ct * ca, -ct * sa, a * st
        for row in range(3):
            r0, r1, r2 = r[3 * row], r[3 * row + 1], r[3 * row + 2]
            r[3 * row] = r0 * m00 + r1 * m10
            r[3 * row + 1] = r0 * m01 + r1 * m11 + r2 * sa
            r[3 * row + 2] = r0 * m02 + r1 * m12 + r2 * ca
            t = r0 * m03 + r1 * m13 + r2 * d
            if row == 0:
                px += t
            elif row == 1:
                py += t
            else:
                pz += t
        P[j + 1, 0], P[j + 1, 1], P[j + 1, 2] = px, py, pz
    P[7, 0], P[7, 1], P[7, 2] = px + r[2] * mount, py + r[5] * mount, pz + r[8] * mount


@njit(**_NO_NRT)
def _rot(r):
    """The nine entries of the row-major rotation r (9,)."""
    return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]


@njit(cache=True, fastmath=False)
def _polylines(u, arm, n, out):
    """The capsule polyline out[i] (8 + n, 3) of each configuration u[i] (9,)."""
    dirs, p_max, coeffs, length = arm[4], arm[5], arm[6], arm[7]
    r = np.empty(9)
    for i in range(u.shape[0]):
        P = out[i]
        fill_rigid(u[i], arm, P, r)
        kappa, cphi, sphi = cc_params(u[i, 6], u[i, 7], u[i, 8], dirs, p_max, coeffs)
        fill_soft(P, n, *_rot(r), P[7, 0], P[7, 1], P[7, 2], kappa, cphi, sphi, length)


@njit(cache=True, fastmath=False)
def _batch(u, arm, model, cap, stop_below, out_c, out_a, out_b):
    """Least clearance and its pair (`rigid_clearance` then `soft_clearance`) of each
    configuration u[i] (9,) into out_c, out_a, out_b (B,); `arm` is `SelfCollision.arm_model`.
    The soft chords are placed only when the ball around the segment is near a rigid capsule
    with soft pairs."""
    dirs, p_max, coeffs, length = arm[4], arm[5], arm[6], arm[7]
    n = model[4].shape[1] - 1
    P = np.empty((8 + n, 3))
    r = np.empty(9)
    for i in range(u.shape[0]):
        ub = u[i]
        fill_rigid(ub, arm, P, r)
        bx, by, bz = P[7, 0], P[7, 1], P[7, 2]
        best, ba, bb = rigid_clearance(P, model, cap, stop_below)
        if best >= stop_below:
            kappa, cphi, sphi = cc_params(ub[6], ub[7], ub[8], dirs, p_max, coeffs)
            mx, my, mz = soft_middle(*_rot(r), bx, by, bz, kappa, cphi, sphi, length)
            if soft_needed(P, model, mx, my, mz, best):
                fill_soft(P, n, *_rot(r), bx, by, bz, kappa, cphi, sphi, length)
                best, ba, bb = soft_clearance(P, model, best, ba, bb, stop_below)
        out_c[i], out_a[i], out_b[i] = best, ba, bb


@njit(cache=True, fastmath=False)
def _all_pairs(P, radii, pair_a, pair_b, out):
    """Exact clearance (m) of every pair k of every polyline: out[i, k] for P (B, N, 3)."""
    for i in range(P.shape[0]):
        for k in range(pair_a.shape[0]):
            a, b = pair_a[k], pair_b[k]
            out[i, k] = segment_distance(P[i], a, b) - radii[a] - radii[b]


def _configurations(u: Array) -> Array:
    """u as a contiguous (B, 9) float array; ValueError unless finite and of that shape."""
    u = np.ascontiguousarray(np.atleast_2d(np.asarray(u, dtype=np.float64)))
    if u.ndim != 2 or u.shape[1] != N_ACTUATIONS or not np.isfinite(u).all():
        raise ValueError(f"configurations must be finite, of shape (B, {N_ACTUATIONS})")
    return u


def arm_model(arm: ArmDescription) -> tuple[object, ...]:
    """The compiled FK's arm tuple: DH table (6, 3), cos and sin alpha (6,), mount m, chamber
    directions (3, 2), p_max kPa, curvature coefficients, soft length m."""
    dh = np.ascontiguousarray(arm.dh, dtype=np.float64)
    return (
        dh,
        np.cos(dh[:, 2]),
        np.sin(dh[:, 2]),
        float(arm.rigid.mount_length),
        np.ascontiguousarray(arm.soft.chamber_dirs, dtype=np.float64),
        float(arm.soft.pressure_max),
        np.asarray(arm.soft.curvature_coeffs, dtype=np.float64),
        float(arm.soft.length),
    )


def polyline(u: Array, arm: ArmDescription, n_soft: int = N_SOFT_CAPSULES) -> Array:
    """The arm's capsule polyline (B, 8 + n_soft, 3), world metres, for configurations u
    (B, 9) rad/kPa: the rigid polyline (base, DH frames 1..6, soft base; as
    `hyreach.backbone.rigid_polyline`) then the soft chord ends at arc lengths k L / n_soft
    (k = 1..n_soft; as `hyreach.backbone.soft_frames`)."""
    u = _configurations(u)
    out = np.empty((len(u), 8 + n_soft, 3))
    _polylines(u, arm_model(arm), n_soft, out)
    return out


def _on_axis(points: Array, origin: Array, axis: Array) -> bool:
    """Whether every point (K, 3) lies on the line through `origin` along unit `axis`."""
    rel = points - origin
    return bool(np.all(np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1) < 1e-9))


@dataclass(frozen=True)
class _Derived:
    radii: Array
    half: Array
    pairs: NDArray[np.int64]
    excluded: dict[tuple[int, int], str]
    kappa_max: float


def _derive(arm: ArmDescription, home: tuple[float, ...], n_soft: int) -> _Derived:
    """Radii, half lengths, the checked pairs and the excluded ones of the capsule model (see
    the module docstring); cached per arm (by its JSON: a description holds arrays, which
    cannot be compared as cache keys), home and chord count."""
    return _derive_cached(arm.model_dump_json(), home, n_soft)


@lru_cache(maxsize=8)
def _derive_cached(arm_json: str, home: tuple[float, ...], n_soft: int) -> _Derived:
    arm = ArmDescription.model_validate_json(arm_json)
    L = arm.soft.length
    ds = L / n_soft
    span = curvature_from_net(np.linspace(0.0, 1.0, 1001), arm.soft.curvature_coeffs)
    k_lo, k_hi = min(0.0, float(span.min())), float(span.max())
    kappa_max = max(abs(k_lo), k_hi)
    radii = np.r_[arm.rigid.link_radii, np.full(n_soft, arm.soft.radius + kappa_max * ds**2 / 8)]
    u_home = np.asarray(home, dtype=float)[None]
    P_home = polyline(u_home, arm, n_soft)
    lengths = np.linalg.norm(np.diff(P_home[0, : N_RIGID_CAPSULES + 1], axis=0), axis=1)
    half = np.r_[lengths / 2, np.full(n_soft, ds / 2)] * (1 + 1e-9) + 1e-12
    n_caps = N_RIGID_CAPSULES + n_soft
    frames = rigid_fk(u_home[:, :N_JOINTS], arm)[0]  # (7, 4, 4): joint j turns about frame j-1's z
    s_end = np.r_[np.zeros(N_RIGID_CAPSULES), np.arange(1, n_soft + 1) * ds]  # arc at b's end

    def frame(c: int) -> int:  # the DH frame capsule c is fixed in (soft: the flange, frame 6)
        return c + 1 if c < N_JOINTS else N_JOINTS

    def chain(j: int, b: int) -> float:  # m: joint j's origin to capsule b's far end, bound
        return float(lengths[j - 1 : min(b, N_RIGID_CAPSULES - 1) + 1].sum() + s_end[b])

    excluded: dict[tuple[int, int], str] = {}
    groups: dict[tuple[tuple[int, ...], bool, bool], list[tuple[int, int]]] = {}
    at_home = np.empty((1, 1))
    for a in range(n_caps):
        for b in range(a + 1, n_caps):
            pa, pb = np.array([a]), np.array([b])
            _all_pairs(P_home, radii, pa, pb, at_home)
            if b == a + 1:
                excluded[(a, b)] = "adjacent"
            elif a >= N_RIGID_CAPSULES:
                excluded[(a, b)] = "soft-soft"
            elif at_home[0, 0] < 0.0:
                excluded[(a, b)] = "home"
            else:
                joints = list(range(frame(a) + 1, frame(b) + 1))  # 1-based joint numbers
                soft = b >= N_RIGID_CAPSULES
                # the last joint turns b's own frame about an axis fixed in it: when that axis
                # carries b, the joint only spins b in place
                if joints and not soft:
                    f = frames[joints[-1] - 1]
                    if _on_axis(P_home[0, b : b + 2], f[:3, 3], f[:3, 2]):
                        joints.pop()
                plane = soft and not _on_axis(
                    P_home[0, a : a + 2], frames[-1][:3, 3], frames[-1][:3, 2]
                )
                if len(joints) + soft + plane <= 2:
                    groups.setdefault((tuple(joints), soft, plane), []).append((a, b))
    lower, upper = arm.actuation_lower, arm.actuation_upper
    for (moving, soft, plane), members in groups.items():
        axes: list[Array] = []
        steps: list[float] = []
        n = SAMPLES_1D if len(moving) + soft + plane == 1 else SAMPLES_2D
        for j in moving:  # a full turn, or the joint's range where it is less
            lo, hi = float(lower[j - 1]), float(upper[j - 1])
            if hi - lo >= 2 * math.pi:
                lo, hi = home[j - 1] - math.pi, home[j - 1] + math.pi
            axes.append(np.linspace(lo, hi, n))
            steps.append((hi - lo) / (n - 1))
        if soft:
            axes.append(np.linspace(k_lo, k_hi, n))
            steps.append((k_hi - k_lo) / (n - 1))
        if plane:
            axes.append(np.linspace(0.0, 2 * math.pi, n, endpoint=False))
            steps.append(2 * math.pi / n)
        grid = (
            np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))
            if axes
            else np.zeros((1, 0))
        )
        u = np.tile(u_home, (len(grid), 1))
        for i, j in enumerate(moving):
            u[:, j - 1] = grid[:, i]
        if soft:
            phi = grid[:, -1] if plane else np.zeros(len(grid))
            u[:, N_JOINTS:] = cc_to_pressures(grid[:, len(moving)], phi, arm.soft)
        P = np.ascontiguousarray(polyline(u, arm, n_soft))
        pa = np.array([a for a, _ in members], dtype=np.int64)
        pb = np.array([b for _, b in members], dtype=np.int64)
        c = np.empty((len(P), len(members)))
        _all_pairs(P, radii, pa, pb, c)
        for k, (a, b) in enumerate(members):
            bound = sum(chain(j, b) * st for j, st in zip(moving, steps, strict=False))
            if soft:
                bound += s_end[b] ** 2 * steps[len(moving)]
            if plane:
                bound += s_end[b] * steps[-1]
            if c[:, k].min() > bound + APART_SLACK:
                excluded[(a, b)] = "apart"
    pairs = np.array(
        [(a, b) for a in range(n_caps) for b in range(a + 1, n_caps) if (a, b) not in excluded],
        dtype=np.int64,
    ).reshape(-1, 2)
    return _Derived(radii, half, pairs, excluded, kappa_max)


@dataclass(frozen=True)
class SelfCheck:
    """Per configuration (B,): whether it self-collides, its least clearance over the checked
    pairs (m; exact below the cap it was checked with, else that cap) and the capsules of the
    closest pair (B, 2) (-1 where none came below the cap)."""

    collides: NDArray[np.bool_]
    clearance: Array
    pair: NDArray[np.int64]


class SelfCollision:
    """The capsule model of the whole arm and its checked pairs (see the module docstring);
    build once per arm (the pair derivation is cached), then call `check` on batches of
    configurations (B, 9) rad/kPa."""

    def __init__(
        self,
        arm: ArmDescription,
        home: Array | tuple[float, ...] = HOME,
        n_soft: int = N_SOFT_CAPSULES,
    ) -> None:
        if n_soft < 2:
            raise ValueError(f"n_soft must be at least 2, got {n_soft}")
        home_t = tuple(float(x) for x in np.asarray(home, dtype=float).reshape(N_ACTUATIONS))
        d = _derive(arm, home_t, int(n_soft))
        self.arm, self.n_soft, self.kappa_max = arm, int(n_soft), d.kappa_max
        self.radii, self.half, self.pairs, self.excluded = d.radii, d.half, d.pairs, d.excluded
        s = np.linspace(0.0, arm.soft.length, n_soft + 1)
        self.names = RIGID_NAMES + tuple(
            f"soft segment {100 * s[k]:.0f}-{100 * s[k + 1]:.0f} cm" for k in range(n_soft)
        )
        rigid = self.pairs[self.pairs[:, 1] < N_RIGID_CAPSULES]
        mask = np.zeros((N_RIGID_CAPSULES, n_soft + 1), dtype=np.bool_)
        for a, b in self.pairs[self.pairs[:, 1] >= N_RIGID_CAPSULES]:
            mask[a, b - N_RIGID_CAPSULES] = True
        mask[:, n_soft] = mask[:, :n_soft].any(axis=1)  # the last column: any soft pair at all
        self.kernel_model = (
            np.ascontiguousarray(self.radii, dtype=np.float64),
            np.ascontiguousarray(self.half, dtype=np.float64),
            np.ascontiguousarray(rigid[:, 0]),
            np.ascontiguousarray(rigid[:, 1]),
            mask,
            float(arm.soft.length / 2),
        )
        """The kernels' model tuple: radii (C,) m, half lengths (C,) m (upper bounds), the
        rigid pairs' capsules a (R,) and b (R,), the rigid-soft pair mask (7, n + 1) bool
        (column n: any) and half the soft segment's length (m)."""
        self.arm_model = arm_model(arm)

    def points(self, u: Array) -> Array:
        """The capsule polyline (B, 8 + n, 3), world metres, of configurations u (B, 9)."""
        return polyline(u, self.arm, self.n_soft)

    def check(self, u: Array, margin: float = 0.0, exact: bool = True) -> SelfCheck:
        """Self-collision of configurations u (B, 9) rad/kPa: a configuration collides when a
        checked pair is less than `margin` m clear. `exact` (default) gives every
        configuration's least clearance and closest pair; otherwise the clearance is only
        exact below `margin` (faster, the same verdict)."""
        u = _configurations(u)
        n = len(u)
        out_c, out_a, out_b = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
        cap = np.inf if exact else float(margin)
        stop = -np.inf if exact else float(margin)
        _batch(u, self.arm_model, self.kernel_model, cap, stop, out_c, out_a, out_b)
        return SelfCheck(out_c < margin, out_c, np.stack([out_a, out_b], axis=1))

    def clearances(self, u: Array) -> Array:
        """Exact clearance (B, P) m of every checked pair (`pairs`) for configurations u
        (B, 9): the slow, complete view (for tests and diagnostics)."""
        P = np.ascontiguousarray(self.points(u))
        out = np.empty((len(P), len(self.pairs)))
        _all_pairs(P, self.radii, self.pairs[:, 0].copy(), self.pairs[:, 1].copy(), out)
        return out

    def describe(self, u: Array, margin: float = 0.0) -> str:
        """The colliding parts of one configuration u (9,), closest first, e.g. "forearm and
        soft segment 14-16 cm (-12 mm)"; empty when it does not self-collide."""
        c = self.clearances(np.asarray(u, dtype=float).reshape(1, -1))[0]
        hit = np.flatnonzero(c < margin)
        hit = hit[np.argsort(c[hit])]
        return ", ".join(
            f"{self.names[self.pairs[k, 0]]} and {self.names[self.pairs[k, 1]]} "
            f"({1000 * c[k]:.0f} mm)"
            for k in hit
        )
