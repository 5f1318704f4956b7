"""A rooted RRT* tree in configuration space: nodes, parents, costs from the root(s), children,
and a growing KD-tree for nearest-neighbour queries in the weighted metric."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hyreach.se3 import Array
from workers.planning.edges import metric_distance
from workers.planning.nearest import GrowingKDTree

EdgeCheck = Callable[[Array, Array], np.ndarray]


class Tree:
    """RRT* tree; several roots are allowed (the goal tree has one per goal configuration)."""

    def __init__(self, roots: Array, w: Array) -> None:
        roots = np.atleast_2d(roots)
        dim = roots.shape[1]
        cap = max(1024, 2 * len(roots))
        self.w = w
        self.nodes = np.empty((cap, dim))
        self.parent = np.full(cap, -1, dtype=np.int64)
        self.cost = np.zeros(cap)
        self.root_of = np.zeros(cap, dtype=np.int64)
        self.children: list[list[int]] = []
        self.kd = GrowingKDTree(dim)
        self.n = 0
        for i, r in enumerate(roots):
            self._append(r, -1, 0.0, i)

    def _append(self, q: Array, parent: int, cost: float, root: int) -> int:
        if self.n == len(self.nodes):
            grow = len(self.nodes)
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
            self.parent = np.concatenate([self.parent, np.full(grow, -1, dtype=np.int64)])
            self.cost = np.concatenate([self.cost, np.zeros(grow)])
            self.root_of = np.concatenate([self.root_of, np.zeros(grow, dtype=np.int64)])
        i = self.n
        self.nodes[i], self.parent[i], self.cost[i], self.root_of[i] = q, parent, cost, root
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self.kd.add(q * self.w)
        self.n += 1
        return i

    def add_child(self, q: Array, parent: int) -> int:
        """Insert q under `parent` (edge already checked), without choosing or rewiring."""
        c = float(self.cost[parent] + metric_distance(self.nodes[parent], q, self.w))
        return self._append(q, parent, c, int(self.root_of[parent]))

    def nearest(self, q: Array) -> int:
        return self.kd.nearest(q * self.w)

    def radius(self, step: float, factor: float) -> float:
        """The RRT* neighbourhood radius: shrinks as (log n / n)^(1/d), kept in [step, 3 step]."""
        d = self.nodes.shape[1]
        shrink = (math.log(self.n + 1) / (self.n + 1)) ** (1 / d)
        return min(3 * step, max(1.001 * step, factor * 2 * step * shrink))

    def extend(self, q_new: Array, near_hint: int, radius: float, edges: EdgeCheck) -> int:
        """Insert q_new (already checked feasible as a configuration) under the cheapest
        neighbour with a feasible edge, then rewire neighbours through it; -1 if none connects."""
        near = self.kd.within(q_new * self.w, radius)
        if near_hint not in near:
            near = np.append(near, near_hint)
        dist = metric_distance(self.nodes[near], q_new, self.w)
        via = self.cost[near] + dist
        order = np.argsort(via)
        k = -1
        for j in order:  # cheapest first; usually the first edge is free, so check lazily
            if edges(self.nodes[near[j]][None], q_new[None])[0]:
                k = int(j)
                break
        if k < 0:
            return -1
        p = int(near[k])
        i = self._append(q_new, p, float(via[k]), int(self.root_of[p]))
        others = near[near != p]
        if len(others):
            cand = self.cost[i] + metric_distance(self.nodes[others], q_new, self.w)
            better = others[cand < self.cost[others] - 1e-12]
            if len(better):
                ok2 = edges(np.repeat(q_new[None], len(better), 0), self.nodes[better])
                for j in better[ok2]:
                    self._reparent(int(j), i)
        return i

    def _reparent(self, j: int, p: int) -> None:
        old = int(self.parent[j])
        if old >= 0:
            self.children[old].remove(j)
        self.parent[j] = p
        self.children[p].append(j)
        delta = (
            self.cost[p]
            + float(metric_distance(self.nodes[j], self.nodes[p], self.w))
            - self.cost[j]
        )
        stack = [j]
        while stack:
            k = stack.pop()
            self.cost[k] += delta
            self.root_of[k] = self.root_of[p]
            stack.extend(self.children[k])

    def path_to_root(self, i: int) -> Array:
        """Configurations (K, dim) from node i up to its root."""
        out = []
        while i >= 0:
            out.append(self.nodes[i])
            i = int(self.parent[i])
        return np.asarray(out)
