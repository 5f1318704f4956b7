"""Where unknown space stands in the way: when no goal configuration is feasible, the IK
solutions that failed only because unknown voxels count as occupied for the rigid links say
where a further view would help: where it blocks the most of them (`unknown_hotspot`), or
the few voxels that block the one nearest to feasible (`nearest_to_clear`). The orchestrator
aims next-best views there and replans."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from hyreach.occupancy import UNKNOWN
from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker

HOTSPOT_RADIUS = 0.05  # m: blocked samples within this of each other count as one place


def unknown_blocked_samples(checker: FeasibilityChecker, configs: Array) -> list[Array]:
    """Per configuration (B, 9) whose rigid links are blocked only by unknown voxels (every
    rigid sample clear of occupied voxels, some within their need of an unknown one; the soft
    segment is not looked at; the arm clear of itself, which no view would change), the world
    positions (k, 3) m of the rigid samples that unknown voxels block."""
    grid = checker.grid
    u = np.atleast_2d(np.asarray(configs, dtype=float))
    if not len(u):
        return []
    pts, need, _ = checker.rigid_samples(u)  # (B, R, 3), (R,)
    need = need[None]
    shape = np.asarray(grid.shape)
    idx, inside = grid.index(pts.reshape(-1, 3))
    idx = np.clip(idx, 0, shape - 1)
    c_occ = grid.clearance("occupied")[idx[:, 0], idx[:, 1], idx[:, 2]].reshape(pts.shape[:2])
    c_free = grid.clearance("free")[idx[:, 0], idx[:, 1], idx[:, 2]].reshape(pts.shape[:2])
    inside = inside.reshape(pts.shape[:2])
    by_unknown = inside & (c_occ < need) & (c_free >= need)
    by_occupied = inside & (c_free < need)
    sc = checker.self_collision
    apart = (
        np.ones(len(u), dtype=bool)
        if sc is None
        else ~sc.check(u, checker.self_need, exact=False).collides
    )
    out = []
    for b in range(len(u)):
        if apart[b] and by_unknown[b].any() and not by_occupied[b].any():
            out.append(pts[b, by_unknown[b]])
    return out


def unknown_hotspot(checker: FeasibilityChecker, configs: Array) -> Array | None:
    """The place (3,) m where unknown space blocks the most configurations (B, 9): the mean of
    the blocked rigid samples within `HOTSPOT_RADIUS` of the sample that has samples of the
    most configurations that near; None when unknown space blocks none of them."""
    per_config = unknown_blocked_samples(checker, configs)
    if not per_config:
        return None
    pts = np.concatenate(per_config)
    owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(per_config)])
    if len(pts) > 2000:  # a subsample is as good a vote and keeps the pairwise step small
        keep = np.random.default_rng(0).choice(len(pts), 2000, replace=False)
        pts, owner = pts[keep], owner[keep]
    near = cKDTree(pts).query_ball_point(pts, HOTSPOT_RADIUS)
    votes = [np.unique(owner[row]).size for row in near]
    best = int(np.argmax(votes))
    return np.asarray(pts[near[best]].mean(axis=0), dtype=float)


def nearest_to_clear(checker: FeasibilityChecker, configs: Array) -> Array | None:
    """Where to look so that one configuration (B, 9) becomes feasible soonest: among those
    whose rigid links only unknown voxels block, the one with the fewest blocked samples; the
    mean (3,) m of the unknown voxels within those samples' needs (what a view must see, not
    the free space in front of it); None when unknown space blocks none of them. (Seeing a few
    voxels frees that configuration; a vote over many spreads the views.)"""
    u = np.atleast_2d(np.asarray(configs, dtype=float))
    per_config = unknown_blocked_samples(checker, u)
    if not per_config:
        return None
    fewest = min(per_config, key=len)
    grid = checker.grid
    reach = float(checker.rigid_samples(u[:1])[1].max())  # m: the largest need
    cells = int(np.ceil(reach / grid.voxel))
    offsets = np.stack(np.meshgrid(*[np.arange(-cells, cells + 1)] * 3, indexing="ij"), -1).reshape(
        -1, 3
    )
    found: list[Array] = []
    for p in fewest:
        idx = grid.index(p)[0] + offsets
        idx = idx[np.all((idx >= 0) & (idx < np.asarray(grid.shape)), axis=1)]
        idx = idx[grid.states[idx[:, 0], idx[:, 1], idx[:, 2]] == UNKNOWN]
        centres = grid.centers(idx)
        found.append(centres[np.linalg.norm(centres - p, axis=1) <= reach])
    voxels = np.concatenate(found)
    spot = voxels.mean(axis=0) if len(voxels) else fewest.mean(axis=0)
    return np.asarray(spot, dtype=float)
