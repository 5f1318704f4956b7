"""Feasibility of hybrid-arm configurations against an occupancy grid (the paper's Eq. 2).

A configuration u (9,) is feasible when no rigid link touches anything (C_r(u) = 0; links are
capsules, checked as spheres every `rigid_spacing` metres with a conservative margin) and at most
`tau` soft-segment backbone samples are in contact (C_s(u) <= tau). The soft segment's shape is
the constant-curvature model of `hyreach`, recomputed for every configuration checked.

Modes: "tube" (default) counts a soft sample as touching when it lies within the segment's
radius of an occupied voxel and refuses any configuration whose backbone passes inside one: the
segment may brush up to tau samples against things but never go through a wall, however thin.
"points" is the paper's literal Eq. 2, the count of soft backbone points inside occupied voxels
(which lets a thin wall be crossed at the cost of a point or two). "tip" is the No-Shape
ablation: only the end effector is checked. Rigid links are capsules in every mode.
`rigid_only` makes every soft sample strict (the Rigid Only arm).
`carve` lists balls (centre (3,) m, radius m[, core m]) around goal objects: the soft segment
may touch those freely (it is meant to reach the goal), while the rigid links still keep clear of
them; occupied voxels are freed only where they are joined to the goal's core (its own radius),
and only inside the core when what joins them runs on past the ball, so nothing else near the
goal (a board in front of it) is carved away (`carved_voxels`).
In every mode a configuration whose arm collides with itself is infeasible
(`hyreach.self_collision`: rigid link against rigid link, soft segment against the rigid arm;
`self_collision=False` turns it off): its capsules must keep the motion margin's share of
clearance (2 / sqrt(3) (margin - 1 mm)), so certified edges keep them apart all along.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from hyreach.arm_description import N_ACTUATIONS, ArmDescription
from hyreach.backbone import rigid_polyline, soft_frames
from hyreach.errors import LimitError
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, UnknownPolicy
from hyreach.se3 import Array
from hyreach.self_collision import SelfCollision
from workers.planning.kernels import (
    MODE_POINTS,
    MODE_TIP,
    MODE_TUBE,
    check_batch,
    check_edges,
    field_at,
)

CheckMode = Literal["tube", "points", "tip"]
_MODES = {"tube": MODE_TUBE, "points": MODE_POINTS, "tip": MODE_TIP}


@dataclass(frozen=True)
class CheckResult:
    """Per configuration: rigid samples in collision (B,), soft samples in contact (B,), soft
    backbone samples inside blocked voxels (B,), whether the arm collides with itself (B,) and
    whether it is feasible (B,)."""

    rigid_hits: NDArray[np.int32]
    soft_hits: NDArray[np.int32]
    soft_inside: NDArray[np.int32]
    self_collides: NDArray[np.bool_]
    feasible: NDArray[np.bool_]


def _clearance_mm(grid: OccupancyGrid, unknown: UnknownPolicy) -> NDArray[np.uint8]:
    """The grid's clearance in whole millimetres, rounded down (so it stays a lower bound) and
    capped at 255 mm: one byte per voxel keeps a 1 cm grid of the workspace in the CPU cache."""
    mm = np.floor(grid.clearance(unknown) * 1000.0)
    return np.ascontiguousarray(np.clip(mm, 0, 255), dtype=np.uint8)


GROUP_SPAN = 0.12  # m: rigid samples are checked in chunks of this length, middle first
SOFT_GROUP_SPAN = 0.05  # m of arc: soft samples likewise
CARVE_REACH = 0.08  # m: beyond every soft need (radius + margins), well below the 255 mm cap
SELF_NEED = 0.0  # m: the self-collision capsules' clearance without the motion margin


Carve = tuple[Array, float] | tuple[Array, float, float]


def ball_parts(ball: Carve) -> tuple[Array, float, float]:
    """(centre (3,) m, radius m, core m) of a carve ball; see `carved_voxels`."""
    centre, radius = np.asarray(ball[0], float), float(ball[1])
    core = float(ball[2]) if len(ball) > 2 else radius
    return centre, radius, min(core, radius)


def carved_voxels(grid: OccupancyGrid, ball: Carve) -> NDArray[np.int64]:
    """Indices (N, 3) of the voxels a carve ball (centre, radius, core) frees: every voxel
    whose centre lies within `radius` plus a voxel (the goal's radius plus the carve margin),
    except occupied voxels that do not belong to the goal. An occupied voxel is the goal's when
    its 26-connected blob of occupied voxels reaches the core (within `core`, the goal's own
    radius, plus half a voxel diagonal); a blob that also runs on past the ball (a board, a
    wall or a shelf the goal touches in the grid) is the goal's only inside the core. So the
    goal's own surface is freed even where it lies outside a radius perception underestimated,
    while a board near the goal is not: not when it stands apart (a goal behind a board would
    otherwise free the board near it, and the soft segment would be planned through it), and
    not beyond the core when the reconstruction joins them (the holes scene's apple, 1.5 cm
    behind the board, with its radius overestimated by 0.7 cm). A ball given as (centre,
    radius) has core = radius."""
    c, radius, core = ball_parts(ball)
    v = grid.voxel
    lo, hi = _ball_block(grid, c, radius + 2 * v, 0.0)
    axes = [np.arange(a, b) for a, b in zip(lo, hi, strict=True)]
    idx = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    d = np.linalg.norm(grid.centers(idx) - c, axis=1)
    inside = d <= radius + v
    occupied = grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] == OCCUPIED
    # the blobs within the ball and one voxel's shell around it: a blob in the shell runs on
    blobs, _ = ndimage.label(
        (occupied & (d <= radius + 2 * v)).reshape(hi - lo), structure=np.ones((3, 3, 3), bool)
    )
    blobs = blobs.reshape(-1)
    in_core = d <= core + np.sqrt(3) / 2 * v
    goal_blobs = np.unique(blobs[in_core & (blobs > 0)])
    running_on = np.unique(blobs[~inside & (blobs > 0)])
    goal = np.isin(blobs, goal_blobs) & (in_core | ~np.isin(blobs, running_on))
    keep = inside & (~occupied | goal)
    return idx[keep]


def _carved_clearance_mm(
    grid: OccupancyGrid,
    unknown: UnknownPolicy,
    balls: Sequence[Carve],
    base_mm: NDArray[np.uint8],
) -> NDArray[np.uint8]:
    """`base_mm` with the clearance recomputed as if every ball's voxels were free
    (`carved_voxels`), within `CARVE_REACH` of each ball: the soft segment's checks only ask
    whether a clearance is below a few centimetres, so farther out the (smaller, hence
    conservative) base values are kept. Each block's distance transform has that much margin
    again, so it is exact where pasted."""
    carved = grid.states.copy()
    for ball in balls:
        sel = carved_voxels(grid, ball)
        carved[sel[:, 0], sel[:, 1], sel[:, 2]] = FREE
    out = base_mm.copy()
    shape = np.asarray(grid.shape)
    margin = CARVE_REACH
    for centre, radius, _ in map(ball_parts, balls):
        c = np.asarray(centre, float)
        in_lo, in_hi = _ball_block(grid, c, radius + grid.voxel, margin)
        out_lo, out_hi = _ball_block(grid, c, radius + grid.voxel, 2 * margin)
        block = carved[out_lo[0] : out_hi[0], out_lo[1] : out_hi[1], out_lo[2] : out_hi[2]]
        blocked = block == OCCUPIED
        if unknown == "occupied":
            blocked |= block == UNKNOWN
        padded = np.pad(blocked, 1, constant_values=False)
        if unknown == "occupied":  # beyond the grid's own faces, cells count as blocked
            for ax in range(3):
                for side, at_face in ((0, out_lo[ax] == 0), (-1, out_hi[ax] == shape[ax])):
                    if at_face:
                        sl = [slice(None)] * 3
                        sl[ax] = slice(side, side + 1) if side == 0 else slice(-1, None)
                        padded[tuple(sl)] = True
        d = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1, 1:-1] * grid.voxel
        mm = np.clip(np.floor(np.maximum(d - grid.voxel * np.sqrt(3) / 2, 0.0) * 1000.0), 0, 255)
        a, b = in_lo - out_lo, in_hi - out_lo
        out[in_lo[0] : in_hi[0], in_lo[1] : in_hi[1], in_lo[2] : in_hi[2]] = mm[
            a[0] : b[0], a[1] : b[1], a[2] : b[2]
        ]
    return out


def _ball_block(
    grid: OccupancyGrid, c: Array, r: float, margin: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Index bounds [lo, hi) of the voxel block covering a ball of radius r + margin."""
    shape = np.asarray(grid.shape)
    lo = np.clip(grid.index(c - r - margin)[0], 0, shape)
    hi = np.clip(grid.index(c + r + margin)[0] + 1, 0, shape)
    return lo, hi


class FeasibilityChecker:
    """Batched feasibility of configurations in one grid; build once, call many times."""

    def __init__(
        self,
        grid: OccupancyGrid,
        arm: ArmDescription,
        tau: int = 5,
        mode: CheckMode = "tube",
        rigid_only: bool = False,
        unknown: UnknownPolicy = "occupied",
        rigid_spacing: float = 0.02,
        motion_margin: float = 0.0,
        carve: Sequence[Carve] | None = None,
        soft_unknown: UnknownPolicy | None = None,
        self_collision: bool = True,
    ) -> None:
        n_soft = arm.backbone.n_soft
        if not 0 <= tau <= n_soft:
            raise LimitError(
                f"tau must be an integer in 0..{n_soft} (soft backbone samples), got {tau}"
            )
        if mode not in _MODES:
            raise LimitError(f"mode must be one of {', '.join(_MODES)}, got {mode!r}")
        self.grid, self.arm, self.tau, self.mode = grid, arm, int(tau), mode
        self.rigid_only = rigid_only
        v = grid.voxel
        half_diag = v * np.sqrt(3) / 2
        self._clearance = _clearance_mm(grid, unknown)
        soft_unknown = unknown if soft_unknown is None or rigid_only else soft_unknown
        self.unknown, self.soft_unknown = unknown, soft_unknown
        self.carve = [ball_parts(b) for b in carve or []]
        soft_base = (
            self._clearance if soft_unknown == unknown else _clearance_mm(grid, soft_unknown)
        )
        self._soft_clearance = (
            _carved_clearance_mm(grid, soft_unknown, carve, soft_base) if carve else soft_base
        )
        self._outside = 0.0 if unknown == "occupied" else 255.0
        dh = arm.dh
        lengths = np.r_[np.abs(dh[:, 0]) + np.abs(dh[:, 1]), arm.rigid.mount_length]
        # polyline segment s runs from point s to s+1: 0 base column (skipped: it only spins about
        # its own axis), 1..5 the DH links, 6 flange -> soft base. (The UR5e's DH links each have
        # either d or a non-zero, so |d| + |a| is the segment length.)
        seg, frac, need = [], [], []
        for s in range(1, 7):
            n = max(2, int(np.ceil(lengths[s] / rigid_spacing)) + 1)
            spacing = lengths[s] / (n - 1)
            for f in np.linspace(0.0, 1.0, n):
                seg.append(s)
                frac.append(f)
                need.append(arm.rigid.link_radii[s] + spacing / 2 + half_diag)
        self._rigid_seg = np.asarray(seg, dtype=np.int64)
        self._rigid_frac = np.asarray(frac, dtype=np.float64)
        # chunks of at most GROUP_SPAN metres of a link, checked first at their middle
        starts, g_seg, g_frac, g_half = [0], [], [], []
        i = 0
        while i < len(seg):
            s = seg[i]
            j = i
            while (
                j + 1 < len(seg)
                and seg[j + 1] == s
                and (frac[j + 1] - frac[i]) * lengths[s] <= GROUP_SPAN
            ):
                j += 1
            g_seg.append(s)
            g_frac.append((frac[i] + frac[j]) / 2)
            g_half.append((frac[j] - frac[i]) / 2 * lengths[s])
            starts.append(j + 1)
            i = j + 1
        self._group_start = np.asarray(starts, dtype=np.int64)
        self._group_seg = np.asarray(g_seg, dtype=np.int64)
        self._group_frac = np.asarray(g_frac, dtype=np.float64)
        self._group_half = np.asarray(g_half, dtype=np.float64)
        if not 0.0 <= motion_margin <= 0.05:
            raise LimitError(f"motion_margin must be in 0..0.05 m, got {motion_margin}")
        self.motion_margin = float(motion_margin)
        self._rigid_need = (np.asarray(need, dtype=np.float64) + motion_margin) * 1000.0  # mm
        self._group_need = np.array(
            [
                self._rigid_need[a:b].max() + (h + 3 * half_diag) * 1000.0 + 1.0 + 1e-6
                for a, b, h in zip(
                    self._group_start[:-1], self._group_start[1:], self._group_half, strict=True
                )
            ]
        )
        soft_spacing = arm.soft.length / n_soft
        self._soft_ds = float(soft_spacing)  # soft sample i at arc length (i + 1) soft_ds
        if rigid_only:  # a rigid link of the segment's length: strict, capsule margin
            soft_need = arm.soft.radius + soft_spacing / 2 + half_diag
        elif mode == "points":
            soft_need = 0.0  # set below: voxel membership
        else:  # within the segment's radius, as the field measures it (the field runs about
            # (sqrt(3) - 1) / 2 voxel below the distance to the nearest surface)
            soft_need = arm.soft.radius - v * (np.sqrt(3) - 1) / 2
        self._soft_need = (soft_need + motion_margin) * 1000.0  # mm
        # The field F is read by trilinear interpolation. For the rigid links F - half a voxel
        # diagonal lower-bounds the true distance (that half diagonal is in their needs); for the
        # soft segment F itself is the measure: a sample touches when F < radius and penetrates
        # when F < 1 mm (every point inside a blocked voxel has F <= 0). With a motion margin m,
        # a sample passing at F >= need + m keeps F >= need within (m - 1 mm) 2 / sqrt(3) of it
        # (F is at most sqrt(3) times as steep as the distance; 1 mm for quantisation), which is
        # what edge densification guarantees, so edges hold between their samples.
        self._pen_need = motion_margin * 1000.0 + 1.0  # mm
        if mode == "points":
            self._soft_need = 1e-3  # membership: the field is exactly 0 only in blocked voxels
        # workspace displacement bound (m) per unit of each actuation: a joint moves no point
        # farther than its distance to the tip; a kPa bends the tip by at most L^2 dkappa/dm / p_max
        dh = arm.dh
        lengths_after = np.abs(dh[:, 0]) + np.abs(dh[:, 1])
        reach_after = [
            float(lengths_after[j:].sum() + arm.rigid.mount_length + arm.soft.length)
            for j in range(6)
        ]
        slope = np.r_[[(k + 1) * c for k, c in enumerate(arm.soft.curvature_coeffs)][::-1]]
        dk = float(np.max(np.polyval(slope, np.linspace(0, 1, 11))))
        per_kpa = 2 * arm.soft.length**2 * max(dk, 1.0) / arm.soft.pressure_max
        self.displacement_per_unit = np.r_[reach_after, [per_kpa] * 3]
        self._dirs = np.ascontiguousarray(arm.soft.chamber_dirs, dtype=np.float64)
        self._coeffs = np.asarray(arm.soft.curvature_coeffs, dtype=np.float64)
        self._dh = np.ascontiguousarray(dh, dtype=np.float64)
        self._cos_alpha = np.cos(self._dh[:, 2])
        self._sin_alpha = np.sin(self._dh[:, 2])
        # soft samples in chunks of at most SOFT_GROUP_SPAN of arc, skipped when their middle is
        # clear by more than any sample's need plus the slope bound over the half chunk (in
        # "points" mode plus the distance to a sample's voxel centre, which it is read at)
        per = max(1, int(SOFT_GROUP_SPAN / soft_spacing))
        self._soft_group_start = np.r_[np.arange(0, n_soft, per), n_soft].astype(np.int64)
        half_chunk = (np.diff(self._soft_group_start) - 1) / 2 * soft_spacing
        need_mm = max(self._soft_need, self._pen_need)
        if mode == "points":
            need_mm += np.sqrt(3) * half_diag * 1000.0
        self._soft_group_need = need_mm + np.sqrt(3) * half_chunk * 1000.0 + 1e-6
        # a chunk is skipped only when its middle is this many cells inside the grid's faces
        self._group_pad = int(np.ceil(max(GROUP_SPAN, SOFT_GROUP_SPAN) / 2 / v)) + 2
        # the fields, padded by one cell of the outside value and raveled (see kernels._interp)
        self._padded_shape = np.asarray(grid.shape, dtype=np.int64) + 2
        self._padded_origin = np.asarray(grid.origin, dtype=np.float64) - v
        self._clearance_flat = np.pad(self._clearance, 1, constant_values=self._outside).ravel()
        self._soft_clearance_flat = (
            self._clearance_flat
            if self._soft_clearance is self._clearance
            else np.pad(self._soft_clearance, 1, constant_values=self._outside).ravel()
        )
        # self-collision: capsules at least SELF_NEED apart, plus 2 / sqrt(3) (margin - 1 mm)
        # with the margin (see `kernels._check_config`: the share that certifies edges)
        self.self_collision: SelfCollision | None = SelfCollision(arm) if self_collision else None
        self.self_need = SELF_NEED + 2.0 / np.sqrt(3.0) * max(self.motion_margin - 0.001, 0.0)
        self_kernel = SelfCollision(arm).kernel_model  # (the kernel's types, also when off)

        def self_part(need: float) -> tuple[object, ...]:
            return (*self_kernel, float(need), bool(self_collision))

        arm_part = (self._dh, self._cos_alpha, self._sin_alpha, float(arm.rigid.mount_length))
        field_part = (
            self._dirs,
            float(arm.soft.pressure_max),
            self._coeffs,
            self._clearance_flat,
            self._soft_clearance_flat,
            self._padded_shape,
            self._padded_origin,
            float(v),
            float(self._outside),
        )

        def model(
            rigid_need: Array,
            group_need: Array,
            soft_group_need: Array,
            soft: float,
            pen: float,
            self_need: float,
        ) -> tuple[object, ...]:
            """The kernel's model tuple (`kernels.check_batch`) with these needs (mm; the self
            need in m)."""
            return (
                *arm_part,
                self._rigid_seg,
                self._rigid_frac,
                rigid_need,
                self._group_start,
                self._group_seg,
                self._group_frac,
                group_need,
                self._soft_ds,
                int(n_soft),
                self._soft_group_start,
                soft_group_need,
                self._group_pad,
                float(soft),
                float(pen),
                *field_part,
                self_part(self_need),
            )

        self._model = model(
            self._rigid_need,
            self._group_need,
            self._soft_group_need,
            self._soft_need,
            self._pen_need,
            self.self_need,
        )
        # the same checks with the needs the margin protects (what certified edges guarantee
        # between their checked configurations): every need less the margin, soft membership
        # in "points" mode unchanged
        m_mm = self.motion_margin * 1000.0
        self._plain_model = model(
            self._rigid_need - m_mm,
            self._group_need - m_mm,
            self._soft_group_need - m_mm,
            self._soft_need if mode == "points" else self._soft_need - m_mm,
            self._pen_need - m_mm,
            SELF_NEED,
        )

    @property
    def n_rigid_samples(self) -> int:
        return int(self._rigid_seg.shape[0])

    def rigid_clearance(self, points: Array) -> Array:
        """Clearance (M,) m of world points (M, 3) for the rigid links (unknown voxels count as
        occupied): the field at the voxel holding each point, less half a voxel diagonal (a
        lower bound on the distance to anything blocked); 0 outside the grid."""
        return self._lookup(self._clearance, points, self.grid.voxel * np.sqrt(3) / 2)

    def soft_clearance(self, points: Array) -> Array:
        """The soft segment's field (M,) m at world points (M, 3): what its contact checks read
        (unknown voxels counted as the checker counts them for the soft segment, the goal
        objects carved), at the voxel holding each point; 0 outside the grid. A sample touches
        where it is below the segment's radius and lies inside a blocked voxel where it is 0."""
        return self._lookup(self._soft_clearance, points, 0.0)

    def _lookup(self, field_mm: NDArray[np.uint8], points: Array, less: float) -> Array:
        """`field_mm` at the voxels holding `points` (M, 3), in m, less `less` m (>= 0)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        idx, inside = self.grid.index(pts)
        idx = np.clip(idx, 0, np.asarray(self.grid.shape) - 1)
        mm = field_mm[idx[:, 0], idx[:, 1], idx[:, 2]].astype(float)
        return np.where(inside, np.maximum(mm / 1000.0 - less, 0.0), 0.0)

    def rigid_samples(self, u: Array) -> tuple[Array, Array, NDArray[np.int64]]:
        """The rigid links' check spheres for configurations u (B, 9): centres (B, R, 3) m in
        the world frame, the clearance each needs (R,) m (capsule radius, half spacing, half a
        voxel diagonal and the motion margin), and the backbone polyline segment (R,) each lies
        on (1..5 the DH links, 6 the mount)."""
        poly = rigid_polyline(np.atleast_2d(np.asarray(u, dtype=float)), self.arm)  # (B, 8, 3)
        seg, frac = self._rigid_seg, self._rigid_frac
        pts = poly[:, seg] + frac[None, :, None] * (poly[:, seg + 1] - poly[:, seg])
        return pts, self._rigid_need / 1000.0, seg.copy()

    def _run(
        self, u: Array, stop: int, margin: bool = True
    ) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.int32], NDArray[np.int32]]:
        """(rigid hits, soft hits, soft samples inside blocked voxels, self-collision 0/1) (B,)
        each for configurations u (B, 9) rad/kPa; `stop` as in `kernels.check_batch`; without
        `margin`, against the needs less the motion margin."""
        u = np.ascontiguousarray(np.atleast_2d(np.asarray(u, dtype=np.float64)))
        if u.ndim != 2 or u.shape[1] != N_ACTUATIONS:
            raise LimitError(f"configurations must have shape (B, {N_ACTUATIONS}), got {u.shape}")
        if not np.isfinite(u).all():
            raise LimitError("configurations must be finite numbers")
        rigid = np.zeros(u.shape[0], dtype=np.int32)
        soft = np.zeros(u.shape[0], dtype=np.int32)
        pen = np.zeros(u.shape[0], dtype=np.int32)
        hit = np.zeros(u.shape[0], dtype=np.int32)
        model = self._model if margin else self._plain_model
        check_batch(u, model, _MODES[self.mode], stop, rigid, soft, pen, hit)
        return rigid, soft, pen, hit

    def counts(self, u: Array) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        """(rigid hits (B,), soft hits (B,)) for configurations u (B, 9) rad/kPa."""
        rigid, soft, _, _ = self._run(u, -1)
        return rigid, soft

    def with_tau(self, tau: int) -> FeasibilityChecker:
        """This checker (its grid fields shared, nothing recomputed) allowing `tau` soft samples
        in contact instead (0..its own tau)."""
        if not 0 <= tau <= self.tau:
            raise LimitError(f"tau must be in 0..{self.tau}, got {tau}")
        other = copy.copy(self)
        other.tau = int(tau)
        return other

    def _verdict(
        self,
        rigid: NDArray[np.int32],
        soft: NDArray[np.int32],
        pen: NDArray[np.int32],
        hit: NDArray[np.int32],
    ) -> NDArray[np.bool_]:
        apart = hit == 0
        if self.mode == "tip":
            return (soft == 0) & apart
        if self.rigid_only:
            return (rigid == 0) & (soft == 0) & apart
        if self.mode == "tube":  # may touch (tau), never pass through
            return (rigid == 0) & (soft <= self.tau) & (pen == 0) & apart
        return (rigid == 0) & (soft <= self.tau) & apart

    def _result(
        self,
        rigid: NDArray[np.int32],
        soft: NDArray[np.int32],
        pen: NDArray[np.int32],
        hit: NDArray[np.int32],
    ) -> CheckResult:
        return CheckResult(
            rigid_hits=rigid,
            soft_hits=soft,
            soft_inside=pen,
            self_collides=hit > 0,
            feasible=self._verdict(rigid, soft, pen, hit),
        )

    def check(self, u: Array, margin: bool = True) -> CheckResult:
        """Feasibility of configurations u (B, 9), with the exact counts; `margin` False checks
        the needs without the motion margin (what a certified edge guarantees all along it)."""
        rigid, soft, pen, hit = self._run(u, -1, margin)
        return self._result(rigid, soft, pen, hit)

    def check_displaced(self, u: Array, shift: Array, margin: bool = True) -> CheckResult:
        """`check` of configurations u (B, 9) with the soft segment where a tip sensor puts it:
        the soft sample at arc length s displaced by (s / L) `shift` (3,) m, world frame, from
        the model's arc (nothing at its base, where the rigid kinematics are exact; all of
        `shift` at the tip). The rigid links and the self-collision are checked as `check`
        does (the model's soft arc for the latter). For a closed-loop correction, `shift` is the
        sensed tip less the model's tip at the configuration the arm is at: the segment sags or
        deflects from its model by what its tip shows (gravity on a segment held sideways moves
        its tip 1-2 cm), and the correction is judged where the segment will be, not where the
        model would put it. Without `margin`, against the needs less the motion margin (as
        `check`)."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        shift = np.asarray(shift, dtype=float).reshape(3)
        rigid, _, _, hit = self._run(u, -1, margin)
        m_mm = 0.0 if margin else self.motion_margin * 1000.0
        soft_need = self._soft_need if self.mode == "points" else self._soft_need - m_mm
        n = self.arm.backbone.n_soft
        s: Array = np.arange(1, n + 1, dtype=np.float64) * self._soft_ds  # the kernel's samples
        pts = soft_frames(u, self.arm, s)[:, :, :3, 3] + (s / s[-1])[None, :, None] * shift
        if self.mode == "tip":
            pts = pts[:, -1:]
        flat = np.ascontiguousarray(pts.reshape(-1, 3), dtype=np.float64)
        read = np.empty(len(flat))
        field_at(
            self._soft_clearance_flat,
            self._padded_shape,
            self._padded_origin,
            1.0 / self.grid.voxel,
            flat,
            float(self._outside),
            self.mode == "points",
            read,
        )
        c = read.reshape(len(u), -1)
        soft = (c < soft_need).sum(axis=1).astype(np.int32)
        pen = np.zeros(len(u), np.int32)
        if self.mode != "points":
            pen = (c < self._pen_need - m_mm).sum(axis=1).astype(np.int32)
        return self._result(rigid, soft, pen, hit)

    def feasible(self, u: Array, margin: bool = True) -> NDArray[np.bool_]:
        """Whether each configuration u (B, 9) is feasible; the same verdict as `check`, faster:
        counting stops once it is decided."""
        stop = 0 if self.mode == "tip" or self.rigid_only else self.tau
        return self._verdict(*self._run(u, stop, margin))

    def edges(
        self, starts: Array, ends: Array, n_min: NDArray[np.int64]
    ) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
        """(feasible, configurations checked) (E,) for straight edges starts[e] -> ends[e]
        (E, 9), with early exit at the first infeasible configuration. With a motion margin
        (above 1 mm; not in "points" mode, whose voxel-membership count has no slope bound) the
        whole edge is certified from the clearance (`kernels.check_edges`) and `n_min` is not
        used; otherwise n_min[e] (>= 2) evenly spaced configurations are checked."""
        starts = np.ascontiguousarray(np.atleast_2d(np.asarray(starts, dtype=np.float64)))
        ends = np.ascontiguousarray(np.atleast_2d(np.asarray(ends, dtype=np.float64)))
        if starts.shape != ends.shape or starts.ndim != 2 or starts.shape[1] != N_ACTUATIONS:
            raise LimitError(
                f"edge ends must both have shape (E, {N_ACTUATIONS}), got {starts.shape} and "
                f"{ends.shape}"
            )
        if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
            raise LimitError("configurations must be finite numbers")
        n_min = np.ascontiguousarray(np.broadcast_to(n_min, (len(starts),)), dtype=np.int64)
        ok = np.zeros(len(starts), dtype=np.bool_)
        checked = np.zeros(len(starts), dtype=np.int64)
        stop = 0 if self.mode == "tip" or self.rigid_only else self.tau
        margin_mm = 0.0 if self.mode == "points" else self.motion_margin * 1000.0
        check_edges(
            starts,
            ends,
            self._model,
            _MODES[self.mode],
            stop,
            n_min,
            self.displacement_per_unit,
            margin_mm,
            ok,
            checked,
        )
        return ok, checked
