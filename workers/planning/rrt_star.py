"""Bidirectional RRT* in the hybrid arm's 9-D configuration space.

One tree grows from the start and one from all goal configurations (each a root). Each
iteration samples uniformly within the bounds (with a goal bias), extends one tree by at most
`step` with RRT*'s choose-parent and rewiring, then greedily extends the other tree towards the
new node; when they meet, the joined path is a solution. Trees swap roles every iteration, and
after the first solution the search keeps improving for `refine_iterations`. Every configuration
and edge goes through the shape-aware `FeasibilityChecker`, so the CC shape of the soft segment
is recomputed at every steering step. Growing from both ends finds narrow passages (a hole in a
wall) far sooner than a single tree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible, metric_distance
from workers.planning.problem import PlannerSettings
from workers.planning.tree import Tree


@dataclass(frozen=True)
class SearchResult:
    """A raw path (K, 9) from start to goals[goal_index], or path None when none was found."""

    path: Array | None
    goal_index: int
    iterations: int
    nodes: int


class RRTStar:
    """One search; construct per planning problem."""

    def __init__(
        self,
        checker: FeasibilityChecker,
        settings: PlannerSettings,
        lower: Array,
        upper: Array,
        w: Array,
    ) -> None:
        self.checker, self.s = checker, settings
        self.lower, self.upper, self.w = lower, upper, w
        self.rng = np.random.default_rng(settings.seed)

    def _edges(self, a: Array, b: Array) -> np.ndarray:
        return edges_feasible(self.checker, a, b, self.w, self.s.edge_resolution)

    def _steer(self, tree: Tree, target: Array) -> tuple[int, Array | None]:
        """Nearest node and the feasible configuration one step towards target, if any."""
        i = tree.nearest(target)
        d = float(metric_distance(tree.nodes[i], target, self.w))
        if d < 1e-9:
            return i, None
        q = tree.nodes[i] + (target - tree.nodes[i]) * min(1.0, self.s.step / d)
        return i, (q if self.checker.feasible(q)[0] else None)

    def _connect(self, tree: Tree, target: Array, max_steps: int = 50) -> int:
        """Extend `tree` towards target step by step; the node that reached it, or -1."""
        for _ in range(max_steps):
            i, q = self._steer(tree, target)
            if q is None:
                return -1
            # greedy connection: plain RRT steps (the nearest node is the parent, no rewiring);
            # the nodes join the tree and later RRT* insertions rewire through them
            if not self._edges(tree.nodes[i][None], q[None])[0]:
                return -1
            j = tree.add_child(q, i)
            if float(metric_distance(tree.nodes[j], target, self.w)) < 1e-9:
                return j
        return -1

    def search(self, start: Array, goals: Array, deadline: float) -> SearchResult:
        s, w = self.s, self.w
        order = np.argsort(metric_distance(start, goals, w))
        direct = self._edges(np.repeat(start[None], len(goals), 0)[order], goals[order])
        if direct.any():
            g = int(order[np.flatnonzero(direct)[0]])
            return SearchResult(np.stack([start, goals[g]]), g, 0, 1)
        a, b = Tree(start, w), Tree(goals, w)
        a_is_start = True
        best: Array | None = None
        best_cost, best_goal = np.inf, -1
        after_first = it = 0
        span = self.upper - self.lower
        while it < s.max_iterations and time.perf_counter() < deadline:
            it += 1
            if best is not None:
                after_first += 1
                if after_first > s.refine_iterations:
                    break
            if self.rng.random() < s.goal_bias:
                target = (goals if a_is_start else start[None])[
                    self.rng.integers(len(goals) if a_is_start else 1)
                ]
            else:
                target = self.lower + self.rng.random(len(start)) * span
            i, q = self._steer(a, target)
            if q is not None:
                new = a.extend(q, i, a.radius(s.step, s.rewire_factor), self._edges)
                if new >= 0:
                    met = self._connect(b, a.nodes[new])
                    if met >= 0:
                        pa, pb = a.path_to_root(new)[::-1], b.path_to_root(met)
                        path = (
                            np.concatenate([pa, pb[1:]])
                            if a_is_start
                            else np.concatenate([pb[::-1], pa[::-1][1:]])
                        )
                        cost = float(metric_distance(path[:-1], path[1:], w).sum())
                        if cost < best_cost:
                            goal_tree = b if a_is_start else a
                            goal_node = met if a_is_start else new
                            best, best_cost = path, cost
                            best_goal = int(goal_tree.root_of[goal_node])
            a, b = b, a
            a_is_start = not a_is_start
        if best is None:
            return SearchResult(None, -1, it, a.n + b.n)
        return SearchResult(best, best_goal, it, a.n + b.n)
