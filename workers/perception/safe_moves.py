"""Whether an exploration move keeps the arm clear of what it knows: the occupied voxels of the
grid perception built and the surface the arm stands on.

Two things make the constant-curvature model alone unsafe for this (measured on the PyBullet
arm, `python -m bench.exploration_contacts`):

- *The path a move takes.* A synchronised controller (a UR's `movej`) moves on the straight
  actuation-space line; one that drives every joint at its own speed limit (the simulator's
  position controllers) reaches the joints with small steps first and then turns the rest, a
  different path: between two initial views 12 and 13 that path took the soft segment 15 cm
  under the table in the model, while the straight line stayed 27 cm above it. Both are checked.
- *The soft segment is a body.* It droops and, when the rigid joints start and stop, whips
  (its points strayed from the model by up to 0.97 of their arc length, 19 cm at the tip), so
  the model's shape of it says little during a move. However it bends, a point of it at arc
  length s lies within s of its base: the segment's whole reach (its length, the camera ahead
  of the tip, its radius) is kept clear around the soft base.

The arm must also keep clear of itself (`hyreach.self_collision`: rigid link against rigid link,
the soft segment's model shape against the rigid arm) by `SELF_MARGIN`. That is more than
twice `SAFE_STEP`, so between two checked configurations, which no point moves more than
`SAFE_STEP` apart, two capsules come at most 2 `SAFE_STEP` closer and stay apart.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import backbone_points
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.self_collision import SelfCollision

SAFE_MARGIN = 0.02  # m: exploring keeps the arm this far from anything seen occupied
SAFE_STEP = 0.005  # m: no point of the arm moves farther between two checked configurations
SELF_MARGIN = 0.02  # m: and its capsules this far from each other (> 2 SAFE_STEP)
MAX_LEGS = 32  # the most steps a move is split into to keep near its straight line


def joint_paths(a: Array, b: Array, arm: ArmDescription, n: int) -> Array:
    """Actuations (2 n, 9) along the ways a move from `a` to `b` (9,) may go: `n` on the
    straight actuation-space line (a synchronised controller), then `n` on the path of joints
    that each run at their speed limit until they arrive (the pressures already at `b`'s)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    t = np.linspace(0.0, 1.0, max(2, n))[:, None]
    line = a + t * (b - a)
    d = b[:N_JOINTS] - a[:N_JOINTS]
    v = np.array([j.max_velocity for j in arm.rigid.joints])
    time = t * float(np.max(np.abs(d) / v))  # s
    own = a[:N_JOINTS] + np.sign(d) * np.minimum(np.abs(d), v * time)
    return np.vstack([line, np.hstack([own, np.broadcast_to(b[N_JOINTS:], (len(t), 3))])])


class SafeMoves:
    """Whether a viewpoint, and a move to it by either way of `joint_paths`, keeps the rigid
    links (their backbone samples, each with its link's radius plus half the gap to the next
    sample) `SAFE_MARGIN` m clear of the occupied voxels of `grid` (none given: no obstacle
    known) and above the surface the arm stands on (`mount_z`, world z, where the cameras may
    not have seen it: the table under the arm; the base column stands on it), and the soft
    segment's reach (`soft_reach`, m, around its base) as clear, and the arm's capsules
    `SELF_MARGIN` m clear of each other (`self_collision`); checked every `SAFE_STEP` m of
    motion (a bound: a joint moves no point farther than the arm's length per radian, a chamber
    bends the tip by at most twice the segment's length over its pressure range)."""

    def __init__(
        self, grid: OccupancyGrid | None, arm: ArmDescription, mount_z: float = 0.0
    ) -> None:
        self.grid, self.arm, self.mount_z = grid, arm, mount_z
        self.clearance = None if grid is None else grid.clearance("free")
        length = float(np.abs(arm.dh[:, :2]).sum() + arm.rigid.mount_length + arm.soft.length)
        per_kpa = 2.0 * arm.soft.length / arm.soft.pressure_max
        self.per_unit = np.r_[np.full(N_JOINTS, length), np.full(3, per_kpa)]
        self.n_rigid = arm.backbone.n_rigid
        self._moves: dict[bytes, bool] = {}
        self.self_collision = SelfCollision(arm)
        self.soft_reach = (
            arm.soft.length + arm.camera.forward_offset + arm.soft.radius + SAFE_MARGIN
        )

    def clear(self, u: Array) -> NDArray[np.bool_]:
        """Per configuration of actuations `u` (B, 9): whether it is clear."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        apart = ~self.self_collision.check(u, SELF_MARGIN, exact=False).collides
        bb = backbone_points(u, self.arm)
        pts = bb.points[:, : self.n_rigid]  # the last one is the soft segment's base
        gap = np.linalg.norm(np.diff(pts, axis=1), axis=-1)  # (B, N - 1)
        half = 0.5 * np.maximum(np.pad(gap, ((0, 0), (0, 1))), np.pad(gap, ((0, 0), (1, 0))))
        need = bb.radii[None, : self.n_rigid] + half + SAFE_MARGIN
        need[:, -1] = np.maximum(need[:, -1], self.soft_reach)
        column = np.hypot(pts[..., 0], pts[..., 1]) < 1e-3  # the base, on the mount
        ok = column | (pts[..., 2] - self.mount_z >= need)
        if self.grid is not None and self.clearance is not None:
            idx, inside = self.grid.index(pts)
            idx = np.clip(idx, 0, np.asarray(self.grid.shape) - 1)
            c = self.clearance[idx[..., 0], idx[..., 1], idx[..., 2]]
            ok &= ~inside | (c >= need)
        return np.all(ok, axis=1) & apart

    def pose(self, u: Array) -> bool:
        """Whether the configuration `u` (9,) is clear."""
        return bool(self.clear(np.asarray(u, dtype=float)[None])[0])

    def leg(self, a: Array, b: Array) -> bool:
        """Whether the move from `a` to `b` (9,) is clear whichever way of `joint_paths` the
        arm's controller takes."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        reach = float(np.max(np.abs(b - a) * self.per_unit))
        n = max(2, int(np.ceil(reach / SAFE_STEP)) + 1)
        return bool(self.clear(joint_paths(a, b, self.arm, n)).all())

    def route(self, a: Array, b: Array) -> Array | None:
        """The configurations (K, 9) a clear move from `a` to `b` (9,) goes through, `b` last:
        `b` alone when the direct move is clear (`leg`), else the fewest equal steps along the
        straight actuation-space line (2, 4, ... up to `MAX_LEGS`) whose every step is clear,
        so that an arm driving each joint at its own limit stays near the line; None when the
        line itself is not clear or no such split is."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if self.leg(a, b):
            return b[None]
        reach = float(np.max(np.abs(b - a) * self.per_unit))
        line = a + np.linspace(0.0, 1.0, max(2, int(np.ceil(reach / SAFE_STEP)) + 1))[:, None] * (
            b - a
        )
        if not self.clear(line).all():
            return None
        legs = 2
        while legs <= MAX_LEGS:
            ways = a + np.linspace(0.0, 1.0, legs + 1)[1:, None] * (b - a)
            if all(self.leg(p, q) for p, q in zip([a, *ways[:-1]], ways, strict=True)):
                return ways
            legs *= 2
        return None

    def move(self, a: Array, b: Array) -> bool:
        """Whether the arm can move clear from `a` to `b` (9,), through `route`'s steps."""
        key = np.asarray(a, dtype=float).tobytes() + np.asarray(b, dtype=float).tobytes()
        if key not in self._moves:
            self._moves[key] = self.route(a, b) is not None
        return self._moves[key]


def transit(a: Array, b: Array, safe: SafeMoves) -> Array:
    """The configurations (K, 9) to command, `b` last, to move from `a` to `b` (9,) the way
    exploration checked (`SafeMoves.route`); where no checked way is known (the arm was not
    where it was planned to be), `MAX_LEGS` equal steps along the straight line, so the arm
    at least stays near the line between two checked configurations."""
    ways = safe.route(a, b)
    if ways is not None:
        return ways
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a + np.linspace(0.0, 1.0, MAX_LEGS + 1)[1:, None] * (b - a)
