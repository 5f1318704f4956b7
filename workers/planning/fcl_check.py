"""An independent re-check of configurations and plans with FCL (python-fcl), outside the
compiled checker: exact capsules and spheres against the occupied voxels as an octree, and the
arm's capsules against each other.

The occupancy grid becomes an `fcl.OcTree`. This binding builds one only from octomap's binary
stream, so `octree_stream` writes that stream directly (no octomap needed): a depth-16 tree
whose leaf of key (i + 2^15, j + 2^15, k + 2^15) is voxel (i, j, k). Only blocked voxels are
stored, as occupied leaves, and eight blocked siblings merge into one leaf as octomap prunes.
The tree is placed at the grid's origin, so voxel (i, j, k) is the box
origin + [i, i + 1] x [j, j + 1] x [k, k + 1] voxels. Absent nodes are unknown to FCL, and FCL
never reports them as collisions. "Blocked" is the same as for `FeasibilityChecker`:

- for the rigid links, occupied voxels and, by the checker's `unknown` policy, unknown ones;
- for the soft segment, occupied voxels and, by its `soft_unknown` policy, unknown ones, less
  the goal objects' carved balls (voxels whose centre lies within a ball's radius plus one
  voxel, occupied ones only where joined to the goal's core: `checker.carved_voxels`);
- beyond the grid's faces, as the checker reads its fields there. With `unknown` "occupied",
  the rigid links' field counts the outside as blocked, so a link capsule that is not wholly
  inside the grid's box touches it. That is an exact test, because the box is convex: both
  ends of the segment must be at least the radius inside. The soft segment's field does so only
  when `soft_unknown` is "occupied" too. Otherwise only a sample point that lies beyond the
  faces reads as blocked (the checker's field is padded with 0 there).

What is checked, per configuration (9,):

- the rigid links 1..6 and the mount as `fcl.Capsule`s with the backbone's radii (the base
  column is left out, as the checker leaves it out): each one touching a blocked voxel is a
  rigid hit. The links must be strictly clear;
- the soft segment's backbone samples (the checker's, at arc lengths (i + 1) L / n) as spheres
  of the segment's radius: each one touching a blocked voxel is a contact. In "tube" mode no
  sample point may lie inside one (a point-sized sphere); "points" mode counts the sample
  points inside blocked voxels; "tip" mode checks the tip's sphere alone and no rigid link;
- self-collision: the capsules and pairs of `hyreach.self_collision.SelfCollision` (rigid links
  and the soft chords), each checked pair by `fcl.collide`.

The verdict has the checker's shape: no rigid hit, at most tau contacts (none with
`rigid_only`, or in "tip" mode), no sample inside in "tube" mode, no self-collision. The
checker is conservative for the rigid links: it samples spheres with half a sample spacing and
half a voxel diagonal of margin, on a distance field that underestimates. So no configuration
it passes may show a rigid hit here, and whatever it hits shows here on links grown by
half a spacing, four half voxel diagonals and 1 mm (`inflate`). It counts soft contacts on the
distance field at a threshold near the radius, so the two contact counts agree up to samples
near the threshold. Within half a voxel beyond a face, its field still blends with the cells
inside, so a soft sample there may pass it and not this check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import NDArray

from hyreach.arm_description import ArmDescription
from hyreach.backbone import backbone_points, rigid_polyline
from hyreach.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid, UnknownPolicy
from hyreach.se3 import Array
from hyreach.self_collision import N_RIGID_CAPSULES, SelfCollision
from workers.planning.checker import Carve, CheckMode, FeasibilityChecker, carved_voxels

TREE_DEPTH = 16  # octomap's
KEY_OFFSET = 1 << (TREE_DEPTH - 1)  # the key of coordinate 0
POINT_RADIUS = 1e-6  # m: the sphere standing for a backbone sample point


def octree_stream(blocked: NDArray[np.bool_]) -> bytes:
    """Octomap's binary tree data (`OcTree::writeBinaryData`, depth 16) with an occupied leaf
    for each true voxel of `blocked` (nx, ny, nz); voxel (i, j, k) has key (i, j, k) + 2^15.
    Each node is two bytes holding two bits per child i = 0..7 (i = x + 2 y + 4 z, from the
    keys' bits at that depth): bit 2 i alone marks a free leaf, bit 2 i + 1 alone an occupied
    leaf, both a node with children, neither no child. The nodes with children follow depth
    first. Eight occupied siblings become one occupied leaf; nothing blocked gives a root with
    one free leaf (a root without children would read as occupied)."""
    idx = np.argwhere(blocked).astype(np.int64) + KEY_OFFSET
    if len(idx) == 0:
        return b"\x01\x00"
    shift = TREE_DEPTH + 1

    def pack(a: NDArray[np.int64]) -> NDArray[np.int64]:
        return (a[:, 0] << (2 * shift)) | (a[:, 1] << shift) | a[:, 2]

    # full[d]: codes of nodes at depth d that are occupied leaves (whole blocks); inner[d]: with
    # children. Depth 16 holds the voxels; a node's code is its keys shifted by 16 - d.
    full: list[set[int]] = [set() for _ in range(TREE_DEPTH + 1)]
    inner: list[set[int]] = [set() for _ in range(TREE_DEPTH + 1)]
    level = np.unique(idx, axis=0)
    full[TREE_DEPTH] = set(pack(level).tolist())
    below = level  # nodes (occupied or with children) at depth d + 1, as keys
    below_full = level
    for d in range(TREE_DEPTH - 1, -1, -1):
        parents, counts = np.unique(below_full >> 1, axis=0, return_counts=True)
        whole = parents[counts == 8]
        if len(whole):
            # a whole block: its 8 children leave depth d + 1
            for c in pack(whole).tolist():
                for i in range(8):
                    child = _child(c, i, shift)
                    full[d + 1].discard(child)
                    inner[d + 1].discard(child)
            full[d] = set(pack(whole).tolist())
        all_parents = np.unique(below >> 1, axis=0)
        inner[d] = set(pack(all_parents).tolist()) - full[d]
        below = all_parents
        below_full = whole
    out = bytearray()
    _write(0, 0, full, inner, shift, out)
    return bytes(out)


def _child(code: int, i: int, shift: int) -> int:
    """The code of child i (x + 2 y + 4 z) of the node `code` (one depth down)."""
    mask = (1 << shift) - 1
    x, y, z = (code >> (2 * shift)) & mask, (code >> shift) & mask, code & mask
    return (
        ((2 * x + (i & 1)) << (2 * shift))
        | ((2 * y + ((i >> 1) & 1)) << shift)
        | (2 * z + (i >> 2))
    )


def _write(
    code: int, d: int, full: list[set[int]], inner: list[set[int]], shift: int, out: bytearray
) -> None:
    """Append the node `code` at depth d (with children) and its subtree, depth first."""
    bits = [0, 0]
    kids = []
    for i in range(8):
        child = _child(code, i, shift)
        if child in full[d + 1]:
            bits[i // 4] |= 0b10 << (2 * (i % 4))
        elif child in inner[d + 1]:
            bits[i // 4] |= 0b11 << (2 * (i % 4))
            kids.append(child)
    out += bytes(bits)
    for child in kids:
        _write(child, d + 1, full, inner, shift, out)


def _octree(grid: OccupancyGrid, blocked: NDArray[np.bool_]) -> fcl.CollisionObject:
    """The blocked voxels as an FCL octree placed at the grid's origin."""
    # the binding copies the stream through a vector of (signed) chars: bytes as int8
    data = np.frombuffer(octree_stream(blocked), dtype=np.int8).tolist()
    tree = fcl.OcTree(grid.voxel, data)
    return fcl.CollisionObject(tree, fcl.Transform(np.asarray(grid.origin, dtype=float)))


def _segments(p: Array, q: Array) -> tuple[Array, Array, Array]:
    """Midpoints (..., 3), lengths (...) and rotations (..., 3, 3) taking z along p -> q, for
    segments from p to q (..., 3) m (the identity where they meet)."""
    d = q - p
    n = np.linalg.norm(d, axis=-1)
    z = np.where(n[..., None] > 1e-12, d / np.maximum(n, 1e-12)[..., None], [0.0, 0.0, 1.0])
    helper = np.where(np.abs(z[..., 1:2]) < 0.9, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    return (p + q) / 2, n, np.stack([x, np.cross(z, x), z], axis=-1)


def _capsule(mid: Array, length: float, R: Array, radius: float) -> fcl.CollisionObject:
    """A capsule of `radius` m and axis `length` m along R's z about `mid` (3,) m (a sphere
    when the length is 0)."""
    if length < 1e-12:
        return fcl.CollisionObject(fcl.Sphere(radius), fcl.Transform(mid))
    return fcl.CollisionObject(fcl.Capsule(radius, length), fcl.Transform(R, mid))


def _touches(a: fcl.CollisionObject, b: fcl.CollisionObject) -> bool:
    return bool(fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0)


@dataclass(frozen=True)
class FclResult:
    """Per configuration (B,): rigid links touching blocked voxels, soft samples in contact,
    soft sample points inside blocked voxels, self-collision, and the verdict."""

    rigid_hits: NDArray[np.int32]
    soft_hits: NDArray[np.int32]
    soft_inside: NDArray[np.int32]
    self_collides: NDArray[np.bool_]
    feasible: NDArray[np.bool_]


class FclChecker:
    """The FCL re-check of configurations in one grid, with a `FeasibilityChecker`'s settings
    (see the module docstring); build once per grid (`from_checker`), call `check`. `inflate`
    (m) grows the rigid links, e.g. by the checker's conservative margin to bound it from the
    other side."""

    def __init__(
        self,
        grid: OccupancyGrid,
        arm: ArmDescription,
        tau: int = 5,
        mode: CheckMode = "tube",
        rigid_only: bool = False,
        unknown: UnknownPolicy = "occupied",
        soft_unknown: UnknownPolicy | None = None,
        carve: Sequence[Carve] | None = None,
        self_collision: bool = True,
        inflate: float = 0.0,
    ) -> None:
        self.grid, self.arm, self.tau, self.mode, self.rigid_only = grid, arm, tau, mode, rigid_only
        self.inflate = float(inflate)  # m added to every rigid link's radius (0: as they are)
        soft_unknown = unknown if soft_unknown is None or rigid_only else soft_unknown
        rigid_blocked = grid.states == OCCUPIED
        if unknown == "occupied":
            rigid_blocked = rigid_blocked | (grid.states == UNKNOWN)
        soft_blocked = grid.states == OCCUPIED
        if soft_unknown == "occupied":
            soft_blocked = soft_blocked | (grid.states == UNKNOWN)
        if carve:
            soft_blocked = soft_blocked.copy()
            for ball in carve:
                sel = carved_voxels(grid, ball)
                soft_blocked[sel[:, 0], sel[:, 1], sel[:, 2]] = False
        self.rigid_tree = _octree(grid, rigid_blocked)
        same = np.array_equal(rigid_blocked, soft_blocked)
        self.soft_tree = self.rigid_tree if same else _octree(grid, soft_blocked)
        # beyond the grid's faces: blocked for the rigid links' whole capsules, and for the soft
        # segment's spheres or only its sample points (see the module docstring)
        self.outside = unknown == "occupied"
        self.soft_outside_spheres = self.outside and soft_unknown == "occupied"
        self._lo, self._hi = np.asarray(grid.origin, float), np.asarray(grid.upper, float)
        self.self_collision = SelfCollision(arm) if self_collision else None

    @classmethod
    def from_checker(cls, checker: FeasibilityChecker, inflate: float = 0.0) -> FclChecker:
        """The re-check of what `checker` checks: its grid, arm, tau, mode, unknown policies,
        carved goal objects and self-collision (`inflate` as in the constructor)."""
        return cls(
            checker.grid,
            checker.arm,
            tau=checker.tau,
            mode=checker.mode,
            rigid_only=checker.rigid_only,
            unknown=checker.unknown,
            soft_unknown=checker.soft_unknown,
            carve=checker.carve,
            self_collision=checker.self_collision is not None,
            inflate=inflate,
        )

    def _blocked(
        self, obj: fcl.CollisionObject, tree: fcl.CollisionObject, ends: Array, outside: float
    ) -> bool:
        """Whether `obj`, a capsule or sphere around the points `ends` (K, 3), touches a blocked
        voxel of `tree`, or reaches `outside` m (< 0: never) around `ends` beyond the grid."""
        if outside >= 0 and (
            np.any(ends - outside < self._lo) or np.any(ends + outside > self._hi)
        ):
            return True
        return _touches(obj, tree)

    def check(self, u: Array) -> FclResult:
        """The counts and verdict for configurations u (B, 9) rad/kPa."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        bb = backbone_points(u, self.arm)
        soft_pts = bb.points[:, bb.is_soft]  # (B, n_soft, 3)
        sc = self.self_collision
        poly = sc.points(u) if sc is not None else None
        radii = np.asarray(self.arm.rigid.link_radii) + self.inflate
        r_soft = self.arm.soft.radius
        n = len(u)
        rigid = np.zeros(n, dtype=np.int32)
        soft = np.zeros(n, dtype=np.int32)
        inside = np.zeros(n, dtype=np.int32)
        collides = np.zeros(n, dtype=bool)
        rigid_poly = rigid_polyline(u, self.arm)
        links = _segments(rigid_poly[:, :-1], rigid_poly[:, 1:])
        rigid_out = radii if self.outside else np.full(len(radii), -1.0)
        ball_out = r_soft if self.soft_outside_spheres else -1.0
        point_out = 0.0 if self.outside else -1.0
        caps = _segments(poly[:, :-1], poly[:, 1:]) if poly is not None else None
        for b in range(n):
            if self.mode != "tip":
                for s in range(1, N_RIGID_CAPSULES):
                    link = _capsule(links[0][b, s], links[1][b, s], links[2][b, s], radii[s])
                    ends = rigid_poly[b, s : s + 2]
                    rigid[b] += self._blocked(link, self.rigid_tree, ends, rigid_out[s])
            samples = soft_pts[b, -1:] if self.mode == "tip" else soft_pts[b]
            for p in samples:
                at = p[None]
                point = fcl.CollisionObject(fcl.Sphere(POINT_RADIUS), fcl.Transform(p))
                if self.mode != "points":  # the point is inside only where the sphere touches
                    ball = fcl.CollisionObject(fcl.Sphere(r_soft), fcl.Transform(p))
                    if not self._blocked(ball, self.soft_tree, at, ball_out) and not (
                        point_out >= 0 and self._blocked(point, self.soft_tree, at, point_out)
                    ):
                        continue
                    soft[b] += 1
                in_voxel = self._blocked(point, self.soft_tree, at, point_out)
                inside[b] += in_voxel
                if self.mode == "points":
                    soft[b] += in_voxel
            if sc is not None and caps is not None:
                objs = [
                    _capsule(caps[0][b, c], caps[1][b, c], caps[2][b, c], float(sc.radii[c]))
                    for c in range(len(sc.radii))
                ]
                collides[b] = any(_touches(objs[i], objs[j]) for i, j in sc.pairs)
        apart = ~collides
        if self.mode == "tip":
            feasible = (soft == 0) & apart
        elif self.rigid_only:
            feasible = (rigid == 0) & (soft == 0) & apart
        elif self.mode == "tube":
            feasible = (rigid == 0) & (soft <= self.tau) & (inside == 0) & apart
        else:
            feasible = (rigid == 0) & (soft <= self.tau) & apart
        return FclResult(rigid, soft, inside, collides, feasible)
