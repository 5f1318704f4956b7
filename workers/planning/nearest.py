"""Nearest-neighbour index for a growing tree: a static KD-tree over most points plus a small
brute-force buffer of the newest ones, rebuilt when the buffer grows past sqrt(n)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from hyreach.se3 import Array


class GrowingKDTree:
    """Points (already scaled to the metric) are added one by one; queries are sub-linear."""

    def __init__(self, dim: int, capacity: int = 1024) -> None:
        self._pts = np.empty((capacity, dim))
        self._n = 0
        self._tree: cKDTree | None = None
        self._n_tree = 0

    def __len__(self) -> int:
        return self._n

    def add(self, p: Array) -> int:
        if self._n == len(self._pts):
            self._pts = np.concatenate([self._pts, np.empty_like(self._pts)])
        self._pts[self._n] = p
        self._n += 1
        if self._n - self._n_tree > max(32, int(np.sqrt(self._n))):
            self._tree = cKDTree(self._pts[: self._n])
            self._n_tree = self._n
        return self._n - 1

    def nearest(self, q: Array) -> int:
        """Index of the stored point closest to q."""
        best_i, best_d = -1, np.inf
        if self._tree is not None:
            d, i = self._tree.query(q)
            best_i, best_d = int(i), float(d)
        if self._n > self._n_tree:
            buf = self._pts[self._n_tree : self._n]
            dd = np.linalg.norm(buf - q, axis=1)
            j = int(np.argmin(dd))
            if dd[j] < best_d:
                best_i = self._n_tree + j
        return best_i

    def within(self, q: Array, r: float) -> NDArray[np.int64]:
        """Indices of stored points within distance r of q."""
        out: list[int] = []
        if self._tree is not None:
            out = list(self._tree.query_ball_point(q, r))
        if self._n > self._n_tree:
            buf = self._pts[self._n_tree : self._n]
            out += list(self._n_tree + np.flatnonzero(np.linalg.norm(buf - q, axis=1) <= r))
        return np.asarray(out, dtype=np.int64)
