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


def even_samples(
    checker: FeasibilityChecker, starts: Array, ends: Array, w: Array, resolution: float
) -> NDArray[np.int64]:
    """How many evenly spaced configurations (E,) each edge starts[e] -> ends[e] (E, 9) needs:
    no farther apart than `resolution` (metric units) and, with the checker's motion margin m
    (above 1 mm), moving no point of the arm more than 2 (m - 1 mm) / sqrt(3) between two, so
    that what passes at them with the margin holds all along the edge."""
    starts, ends = np.atleast_2d(starts), np.atleast_2d(ends)
    n = np.maximum(2, np.ceil(metric_distance(starts, ends, w) / resolution).astype(np.int64) + 1)
    if checker.motion_margin > 0.001:
        bound = np.abs(ends - starts) @ checker.displacement_per_unit
        step = 2 * (checker.motion_margin - 0.001) / np.sqrt(3)
        n = np.maximum(n, np.ceil(bound / step).astype(np.int64) + 1)
    return n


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
    return checker.edges(starts, ends, even_samples(checker, starts, ends, w, resolution))[0]


def path_cost(path: Array, w: Array) -> float:
    """Length (metric units) of a piecewise-straight path (K, 9)."""
    return float(metric_distance(path[:-1], path[1:], w).sum()) if len(path) > 1 else 0.0
