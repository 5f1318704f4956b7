"""Ground-truth occupancy grids voxelised from a scene instance (simulator truth).

For ablations ("the planner on the true grid") and planner tests only: perception never uses
this. A voxel is OCCUPIED when a primitive's surface passes within half a voxel of its centre
(or the centre is inside), FREE otherwise; nothing is UNKNOWN.
"""

from __future__ import annotations

import numpy as np

from hyreach.occupancy import FREE, OCCUPIED, OccupancyGrid
from hyreach.primitive_sdf import bounding_box, signed_distance
from hyreach.scene.schema import Primitive
from hyreach.se3 import Array
from sim_backend.scenes.instance import SceneInstance

# The workspace the planner plans in (world frame, m): the table top in front of and around the
# arm, up to 1 m high.
WORKSPACE_LOWER = (-0.45, -0.65, -0.04)
WORKSPACE_UPPER = (1.2, 0.65, 1.0)


def voxelise(
    primitives: tuple[Primitive, ...] | list[Primitive],
    voxel: float = 0.01,
    lower: Array | tuple[float, ...] = WORKSPACE_LOWER,
    upper: Array | tuple[float, ...] = WORKSPACE_UPPER,
) -> OccupancyGrid:
    """A fully known grid with every primitive's voxels OCCUPIED."""
    grid = OccupancyGrid.empty(np.asarray(lower), np.asarray(upper), voxel, fill=FREE)
    shape = np.asarray(grid.shape)
    for prim in primitives:
        lo, hi = bounding_box(prim)
        i0 = np.clip(np.floor((lo - grid.origin) / voxel).astype(int) - 1, 0, shape)
        i1 = np.clip(np.ceil((hi - grid.origin) / voxel).astype(int) + 1, 0, shape)
        if np.any(i1 <= i0):
            continue
        axes = [np.arange(a, b) for a, b in zip(i0, i1, strict=True)]
        ii, jj, kk = np.meshgrid(*axes, indexing="ij")
        idx = np.stack([ii, jj, kk], -1)
        inside = signed_distance(prim, grid.centers(idx)) <= voxel / 2
        sel = idx[inside]
        grid.states[sel[:, 0], sel[:, 1], sel[:, 2]] = OCCUPIED
    return grid


def ground_truth_grid(
    instance: SceneInstance, voxel: float = 0.01, include_goals: bool = True
) -> OccupancyGrid:
    """The scene instance's true occupancy (obstacles, and goal objects unless excluded)."""
    prims: list[Primitive] = list(instance.obstacles)
    if include_goals:
        prims += [g.shape for g in instance.goals]
    return voxelise(prims, voxel)
