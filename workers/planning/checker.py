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
`carve` lists balls (centre (3,) m, radius m) around goal objects: the soft segment may touch
those freely (it is meant to reach the goal), while the rigid links still keep clear of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from hyreach.arm_description import N_ACTUATIONS, ArmDescription
from hyreach.errors import LimitError
from hyreach.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, UnknownPolicy
from hyreach.se3 import Array
from workers.planning.kernels import MODE_POINTS, MODE_TIP, MODE_TUBE, check_batch

CheckMode = Literal["tube", "points", "tip"]
_MODES = {"tube": MODE_TUBE, "points": MODE_POINTS, "tip": MODE_TIP}


@dataclass(frozen=True)
class CheckResult:
    """Per configuration: rigid samples in collision (B,), soft samples in contact (B,), soft
    backbone samples inside blocked voxels (B,), and whether it is feasible (B,)."""

    rigid_hits: NDArray[np.int32]
    soft_hits: NDArray[np.int32]
    soft_inside: NDArray[np.int32]
    feasible: NDArray[np.bool_]


def _clearance_mm(grid: OccupancyGrid, unknown: UnknownPolicy) -> NDArray[np.uint8]:
    """The grid's clearance in whole millimetres, rounded down (so it stays a lower bound) and
    capped at 255 mm: one byte per voxel keeps a 1 cm grid of the workspace in the CPU cache."""
    mm = np.floor(grid.clearance(unknown) * 1000.0)
    return np.ascontiguousarray(np.clip(mm, 0, 255), dtype=np.uint8)


GROUP_SPAN = 0.12  # m: rigid samples are checked in chunks of this length, middle first
CARVE_REACH = 0.08  # m: beyond every soft need (radius + margins), well below the 255 mm cap


def _carved_clearance_mm(
    grid: OccupancyGrid,
    unknown: UnknownPolicy,
    balls: list[tuple[Array, float]],
    base_mm: NDArray[np.uint8],
) -> NDArray[np.uint8]:
    """`base_mm` with the clearance recomputed as if every ball's voxels were free, within
    `CARVE_REACH` of each ball: the soft segment's checks only ask whether a clearance is below
    a few centimetres, so farther out the (smaller, hence conservative) base values are kept.
    Each block's distance transform has that much margin again, so it is exact where pasted."""
    carved = grid.states.copy()
    for centre, radius in balls:
        c = np.asarray(centre, float)
        lo, hi = _ball_block(grid, c, radius + grid.voxel, 0.0)
        axes = [np.arange(a, b) for a, b in zip(lo, hi, strict=True)]
        idx = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        sel = idx[np.linalg.norm(grid.centers(idx) - c, axis=1) <= radius + grid.voxel]
        carved[sel[:, 0], sel[:, 1], sel[:, 2]] = FREE
    out = base_mm.copy()
    shape = np.asarray(grid.shape)
    margin = CARVE_REACH
    for centre, radius in balls:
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
        carve: list[tuple[Array, float]] | None = None,
        soft_unknown: UnknownPolicy | None = None,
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
                self._rigid_need[a:b].max() + np.sqrt(3) * h * 1000.0 + 1e-6
                for a, b, h in zip(
                    self._group_start[:-1], self._group_start[1:], self._group_half, strict=True
                )
            ]
        )
        self._soft_s = np.linspace(0.0, arm.soft.length, n_soft + 1)[1:].astype(np.float64)
        soft_spacing = arm.soft.length / n_soft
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

    @property
    def n_rigid_samples(self) -> int:
        return int(self._rigid_seg.shape[0])

    def counts(self, u: Array) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        """(rigid hits (B,), soft hits (B,)) for configurations u (B, 9) rad/kPa."""
        u = np.ascontiguousarray(np.atleast_2d(np.asarray(u, dtype=np.float64)))
        if u.ndim != 2 or u.shape[1] != N_ACTUATIONS:
            raise LimitError(f"configurations must have shape (B, {N_ACTUATIONS}), got {u.shape}")
        if not np.isfinite(u).all():
            raise LimitError("configurations must be finite numbers")
        rigid = np.zeros(u.shape[0], dtype=np.int32)
        soft = np.zeros(u.shape[0], dtype=np.int32)
        pen = np.zeros(u.shape[0], dtype=np.int32)
        check_batch(
            u,
            self._dh,
            self.arm.rigid.mount_length,
            self._rigid_seg,
            self._rigid_frac,
            self._rigid_need,
            self._group_start,
            self._group_seg,
            self._group_frac,
            self._group_need,
            self._soft_s,
            self._soft_need,
            self._pen_need,
            self._dirs,
            self.arm.soft.pressure_max,
            self._coeffs,
            self._clearance,
            self._soft_clearance,
            self.grid.origin,
            self.grid.voxel,
            self._outside,
            _MODES[self.mode],
            rigid,
            soft,
            pen,
        )
        self._last_pen = pen
        return rigid, soft

    def check(self, u: Array) -> CheckResult:
        """Feasibility of configurations u (B, 9)."""
        rigid, soft = self.counts(u)
        pen = self._last_pen
        if self.mode == "tip":
            ok = soft == 0
        elif self.rigid_only:
            ok = (rigid == 0) & (soft == 0)
        elif self.mode == "tube":  # may touch (tau), never pass through
            ok = (rigid == 0) & (soft <= self.tau) & (pen == 0)
        else:
            ok = (rigid == 0) & (soft <= self.tau)
        return CheckResult(rigid_hits=rigid, soft_hits=soft, soft_inside=pen.copy(), feasible=ok)

    def feasible(self, u: Array) -> NDArray[np.bool_]:
        return self.check(u).feasible

    def edge_feasible(self, u_a: Array, u_b: Array, resolution: float, metric: Array) -> bool:
        """Whether the straight segment u_a -> u_b (9,) is feasible at every interpolated
        configuration no farther apart than `resolution` in the weighted metric (9,) weights."""
        d = float(np.linalg.norm((np.asarray(u_b) - np.asarray(u_a)) * metric))
        n = max(2, int(np.ceil(d / resolution)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(self.feasible(u_a + t * (u_b - u_a)).all())
