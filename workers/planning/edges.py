"""Checking many straight configuration-space edges in one batched feasibility call."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hyreach.errors import LimitError
from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker


def metric_distance(a: Array, b: Array, w: Array) -> Array:
    """Weighted Euclidean distance between configurations (..., 9)."""
    return np.asarray(np.linalg.norm((np.asarray(b) - np.asarray(a)) * w, axis=-1))


def edges_feasible(
    checker: FeasibilityChecker, starts: Array, ends: Array, w: Array, resolution: float
) -> NDArray[np.bool_]:
    """Feasibility of E straight edges starts[e] -> ends[e] (E, 9), all along each edge.

    With the checker's motion margin (above 1 mm) an edge is certified by conservative
    advancement on the clearance field (`FeasibilityChecker.edges`): as few configurations as
    the clearance allows, and no configuration on the edge left uncovered. In "points" mode, or
    without a margin, configurations are checked evenly, no farther apart than `resolution`
    (metric units) and, with a margin, close enough that it covers the motion in between."""
    starts = np.atleast_2d(np.asarray(starts, dtype=np.float64))
    ends = np.atleast_2d(np.asarray(ends, dtype=np.float64))
    if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
        raise LimitError("edge ends must be finite configurations")
    d = metric_distance(starts, ends, w)
    n = np.maximum(2, np.ceil(d / resolution).astype(np.int64) + 1)
    if checker.motion_margin > 0.001:
        # between two samples no point of the arm moves more than 2 (m - 1 mm) / sqrt(3), so
        # what passes at the samples with the margin m holds all along the edge
        bound = np.abs(ends - starts) @ checker.displacement_per_unit
        step = 2 * (checker.motion_margin - 0.001) / np.sqrt(3)
        n = np.maximum(n, np.ceil(bound / step).astype(np.int64) + 1)
    return checker.edges(starts, ends, n)[0]


def path_cost(path: Array, w: Array) -> float:
    """Length (metric units) of a piecewise-straight path (K, 9)."""
    return float(metric_distance(path[:-1], path[1:], w).sum()) if len(path) > 1 else 0.0
