"""Approach candidates around a goal object: directions from which the tip can come at it
through known-free space. Used on ground-truth grids (tests, ablations, `hyreach plan`) and by
perception on the grid it reconstructed."""

from __future__ import annotations

import numpy as np

from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array


def sphere_directions(n: int) -> Array:
    """n roughly uniform unit vectors (n, 3) (a Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def approach_candidates(
    grid: OccupancyGrid,
    target: Array,
    radius: float,
    towards: Array | None = None,
    count: int = 8,
    n_dirs: int = 64,
    clear_length: float = 0.2,
    standoff: float = 0.005,
) -> list[GoalCandidate]:
    """Up to `count` candidates for a goal object at `target` (3,) m of `radius` m: approach
    directions whose ray, from the object's surface out to `clear_length` metres, crosses no
    occupied voxel, ranked by how directly they face `towards` (the arm's base, by default),
    each the tip placed `standoff` metres off the surface. Directions from below the object's
    centre are skipped (the table)."""
    target = np.asarray(target, dtype=float)
    dirs = sphere_directions(n_dirs)  # from the object outwards
    dirs = dirs[dirs[:, 2] > -0.2]
    steps = np.linspace(radius + grid.voxel, radius + clear_length, 24)
    rays = target + dirs[:, None, :] * steps[None, :, None]
    free = np.asarray(~grid.blocked(rays, "occupied").any(axis=1), dtype=bool)
    to_arm = (np.zeros(3) if towards is None else np.asarray(towards, float)) - target
    to_arm /= np.linalg.norm(to_arm) or 1.0
    score = dirs @ to_arm
    order = [i for i in np.argsort(-score) if free[i]]
    out: list[GoalCandidate] = []
    for i in order:
        approach = -dirs[i]  # the tip moves against the outward direction
        if any(np.dot(approach, c.approach) > 0.9 for c in out):
            continue  # keep the candidates distinct
        pos = target + dirs[i] * (radius + standoff)
        out.append(
            GoalCandidate(
                position=tuple(pos),
                approach=tuple(approach),
                target=tuple(target),
                target_radius=float(radius),
            )
        )
        if len(out) == count:
            break
    return out
