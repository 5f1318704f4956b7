"""Checking many straight configuration-space edges in one batched feasibility call."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker


def metric_distance(a: Array, b: Array, w: Array) -> Array:
    """Weighted Euclidean distance between configurations (..., 9)."""
    return np.asarray(np.linalg.norm((np.asarray(b) - np.asarray(a)) * w, axis=-1))


def edges_feasible(
    checker: FeasibilityChecker, starts: Array, ends: Array, w: Array, resolution: float
) -> NDArray[np.bool_]:
    """Feasibility of E straight edges starts[e] -> ends[e] (E, 9): every configuration on the
    edge no farther than `resolution` (metric units) from a checked one, both ends included, and,
    when the checker has a motion margin, close enough that the margin covers the motion in
    between (a continuous guarantee, not only at the samples)."""
    starts = np.atleast_2d(starts)
    ends = np.atleast_2d(ends)
    d = metric_distance(starts, ends, w)
    n = np.maximum(2, np.ceil(d / resolution).astype(int) + 1)
    if checker.motion_margin > 0.001:
        # between two samples no point of the arm moves more than 2 (m - 1 mm) / sqrt(3), so
        # what passes at the samples with the margin m holds all along the edge
        bound = np.abs(ends - starts) @ checker.displacement_per_unit
        step = 2 * (checker.motion_margin - 0.001) / np.sqrt(3)
        n = np.maximum(n, np.ceil(bound / step).astype(int) + 1)
    offsets = np.concatenate([[0], np.cumsum(n)])
    t = np.concatenate([np.linspace(0.0, 1.0, k) for k in n])
    which = np.repeat(np.arange(len(n)), n)
    pts = starts[which] + t[:, None] * (ends[which] - starts[which])
    ok = checker.feasible(pts)
    return np.asarray(np.logical_and.reduceat(ok, offsets[:-1]))


def path_cost(path: Array, w: Array) -> float:
    """Length (metric units) of a piecewise-straight path (K, 9)."""
    return float(metric_distance(path[:-1], path[1:], w).sum()) if len(path) > 1 else 0.0
