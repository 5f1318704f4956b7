"""Shortcutting a feasible path (the paper's post-processing): replace a stretch by the straight
edge between its ends whenever that edge is feasible. In a Euclidean metric a straight edge is
never longer than the stretch it replaces, so the cost never rises; only checked edges are
kept, so feasibility is never lost."""

from __future__ import annotations

import itertools

import numpy as np

from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible, metric_distance


def shortcut(
    path: Array,
    checker: FeasibilityChecker,
    w: Array,
    resolution: float,
    rounds: int,
    rng: np.random.Generator,
) -> Array:
    """A shortened copy of `path` (K, 9)."""
    p = [np.asarray(x, dtype=float) for x in path]
    for _ in range(rounds):
        if len(p) < 3:
            break
        i, j = sorted(rng.choice(len(p), size=2, replace=False))
        if j - i < 2:
            continue
        if edges_feasible(checker, p[i], p[j], w, resolution)[0]:
            p = p[: i + 1] + p[j:]
    # a final greedy pass: from each kept waypoint jump to the farthest reachable one
    out = [p[0]]
    i = 0
    while i < len(p) - 1:
        nxt = i + 1
        for k in range(len(p) - 1, i + 1, -1):  # farthest first, stop at the first that is free
            if edges_feasible(checker, p[i], p[k], w, resolution)[0]:
                nxt = k
                break
        out.append(p[nxt])
        i = nxt
    return np.asarray(out)


def densify(path: Array, w: Array, max_step: float) -> Array:
    """Insert points on the path's straight edges so that consecutive waypoints are at most
    `max_step` apart in the metric."""
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(float(metric_distance(a, b, w)) / max_step)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * (k / n))
    return np.asarray(out)
