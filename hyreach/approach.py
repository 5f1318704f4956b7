"""Approach candidates around a goal object: directions from which the tip can come at it
through known-free space. Used on ground-truth grids (tests, ablations, `hyreach plan`) and by
perception on the grid it reconstructed."""

from __future__ import annotations

import numpy as np

from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid, UnknownPolicy
from hyreach.se3 import Array

CARVE_MARGIN = 0.02  # m: a goal object's surroundings, beyond its estimated radius, that the
# soft segment may touch freely (the planner's carve) and that approach rays start beyond:
# perception's located centre and radius are off by 1-4 cm in foliage, so the object's own
# reconstructed surface can lie outside the estimated sphere and would otherwise block the tip.


SURFACE_TUBE = 0.007  # m: surface points this close to an approach ray are where it meets it


def surface_distances(
    target: Array, radius: float, dirs: Array, surface: Array, tube: float = SURFACE_TUBE
) -> Array:
    """Per outward direction (N, 3): how far (m) from `target` (3,) m its ray meets the object,
    from the `surface` points (M, 3) m (world) within `tube` m of the ray: the mean projection
    onto the ray of those in its front layer (within 2 `tube` of the outermost; on a face
    crossed at 45 degrees that is all of them, centred on where the ray meets it), at most
    `radius` (the enclosing sphere); `radius` where no point is that close (a side no view
    saw). A box, a mug or a banana has its surface well inside the sphere that encloses it, so
    a stand-off from that sphere leaves the tip centimetres short."""
    rel = np.asarray(surface, float).reshape(-1, 3) - np.asarray(target, float)
    along = rel @ dirs.T  # (M, N) m
    lateral_sq = np.sum(rel * rel, axis=1)[:, None] - along**2
    near = (lateral_sq <= tube * tube) & (along > 0)
    outer = np.where(near, along, -np.inf).max(axis=0, initial=-np.inf)  # (N,)
    front = near & (along >= outer[None] - 2 * tube)
    count = front.sum(axis=0)
    met = np.where(front, along, 0.0).sum(axis=0) / np.maximum(count, 1)
    return np.where(count > 0, np.minimum(met, radius), radius)


def sphere_directions(n: int) -> Array:
    """n roughly uniform unit vectors (n, 3) (a Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def clear_lengths(
    grid: OccupancyGrid,
    target: Array,
    radius: float,
    dirs: Array,
    margin: float,
    length: float,
    unknown: UnknownPolicy = "occupied",
) -> Array:
    """Per outward direction (N, 3): how far (m, from the object's surface, at most `length`)
    its ray runs through no occupied voxel (nor unknown one, by `unknown`), checked from
    `margin` m beyond the surface on."""
    steps = np.arange(radius + margin + grid.voxel / 2, radius + length + 1e-9, grid.voxel / 2)
    rays = np.asarray(target, float) + dirs[:, None, :] * steps[None, :, None]
    blocked = grid.blocked(rays, unknown)
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(steps))
    ends = np.r_[steps - grid.voxel / 2, radius + length] - radius
    return np.minimum(ends[first], length)


def tube_clear(
    grid: OccupancyGrid,
    target: Array,
    radius: float,
    dirs: Array,
    margin: float,
    length: float,
    tube: float,
) -> Array:
    """Per outward direction (N, 3): whether six lines parallel to its ray, `tube` m off it,
    are clear of occupied voxels as far as the ray is checked (`clear_lengths`): room for the
    soft segment's body, not only its backbone (a ray grazing a hole's rim has none)."""
    helper = np.where(np.abs(dirs[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(dirs, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(dirs, e1)
    ok = np.ones(len(dirs), dtype=bool)
    for phi in np.arange(6) * np.pi / 3:
        shift = tube * (np.cos(phi) * e1 + np.sin(phi) * e2)  # (N, 3)
        steps = np.arange(radius + margin + grid.voxel / 2, radius + length + 1e-9, grid.voxel / 2)
        rays = (
            np.asarray(target, float) + shift[:, None, :] + dirs[:, None, :] * steps[None, :, None]
        )
        ok &= ~grid.blocked(rays, "occupied").any(axis=1)
    return ok


def approach_candidates(
    grid: OccupancyGrid,
    target: Array,
    radius: float,
    towards: Array | None = None,
    count: int = 8,
    n_dirs: int = 256,
    clear_length: float = 0.2,
    standoff: float = 0.005,
    margin: float = CARVE_MARGIN,
    min_clear: float = 0.06,
    tube: float = 0.02,
    surface: Array | None = None,
    half_height: float | None = None,
) -> list[GoalCandidate]:
    """Up to `count` candidates for a goal object at `target` (3,) m of `radius` m, each the
    tip placed `standoff` metres off the surface, approaching along the inward direction: the
    surface is the sphere of `radius`, or, given the object's reconstructed `surface` points
    (M, 3) m, where the approach ray meets them (`surface_distances`; the sphere where it
    meets none).
    First the directions whose ray, from the object's surface out to `clear_length` metres,
    crosses no occupied voxel, ranked by how directly they face `towards` (the arm's base, by
    default), those with room for a tube of radius `tube` m around the ray (the soft
    segment's) before those without; then, while fewer than `count`, those clear for at
    least `min_clear` m, longest clear first (in foliage few rays are clear for a whole
    soft-segment length, and the segment can bend round what lies beyond). Rays are checked
    from `margin` m beyond the surface (the object's own voxels there may be touched, see
    `CARVE_MARGIN`), through known-free space: unknown voxels block them. Candidates differ by
    more than ~25 degrees; directions from below the object's centre are skipped (the
    table). An upright object's `half_height` (m) goes into the candidates
    (`GoalCandidate.target_half_height`), for the planner's goal region; the rays and the
    surface here stay on the sphere of `radius` (a horizontal radius understated from a partly
    seen top face then blocks the rays from above, which sends the reach to look again)."""
    target = np.asarray(target, dtype=float)
    dirs = sphere_directions(n_dirs)  # from the object outwards
    dirs = dirs[dirs[:, 2] > -0.2]
    clear = clear_lengths(grid, target, radius, dirs, margin, clear_length)
    to_arm = (np.zeros(3) if towards is None else np.asarray(towards, float)) - target
    to_arm /= np.linalg.norm(to_arm) or 1.0
    score = dirs @ to_arm
    free = clear >= clear_length - 1e-9
    roomy = free & np.asarray(
        tube_clear(grid, target, radius, dirs, margin, clear_length, tube), bool
    )
    partial = ~free & (clear >= min_clear)
    by_score = np.argsort(-score)
    order = [i for i in by_score if roomy[i]] + [i for i in by_score if free[i] and not roomy[i]]
    order += [i for i in np.lexsort((-score, -np.round(clear, 2))) if partial[i]]
    reach = (
        np.full(len(dirs), radius)
        if surface is None or not len(surface)
        else surface_distances(target, radius, dirs, surface)
    )
    out: list[GoalCandidate] = []
    for i in order:
        approach = -dirs[i]  # the tip moves against the outward direction
        if any(np.dot(approach, c.approach) > 0.9 for c in out):
            continue  # keep the candidates distinct
        pos = target + dirs[i] * (reach[i] + standoff)
        out.append(
            GoalCandidate(
                position=tuple(pos),
                approach=tuple(approach),
                target=tuple(target),
                target_radius=float(radius),
                target_half_height=half_height,
            )
        )
        if len(out) == count:
            break
    return out
