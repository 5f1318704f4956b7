"""Training pairs (current, goal) formed from the collected samples.

Every sample j is a goal whose label is the actuation recorded at it, `applied[j]`. Its current
poses are other samples' sensed poses:
  * near pairs: samples among j's `k_near` nearest neighbours in normalised actuation space, as
    in closed loop, where the arm is already close to the configuration that reaches the goal
    (they tell the network which of the redundant configurations it is near);
  * far pairs: samples drawn uniformly, as at the first step towards a distant waypoint;
  * the self pair (current = goal, relative pose = identity): "hold here".
The neighbour table is computed once; which near and far partners a goal gets is redrawn every
epoch from a seeded generator, so training sees many pairs from a fixed set of samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from hyreach.se3 import Array


@dataclass(frozen=True)
class PairSampler:
    """Draws (current, goal) index pairs within one split.

    `goals` (G,) and `currents` (C,) index the dataset rows; `neighbours` (G, k_near) indexes
    `currents` by actuation distance to each goal."""

    goals: np.ndarray
    currents: np.ndarray
    neighbours: np.ndarray
    n_near: int
    n_far: int

    @classmethod
    def build(
        cls,
        u_norm: Array,
        goals: np.ndarray,
        currents: np.ndarray,
        k_near: int = 16,
        n_near: int = 4,
        n_far: int = 3,
    ) -> PairSampler:
        """`u_norm` (N, 9): every row's actuation, normalised to [-1, 1]."""
        k = min(k_near + 1, len(currents))
        _, nb = cKDTree(u_norm[currents]).query(u_norm[goals], k=k)
        nb = np.asarray(nb).reshape(len(goals), k)
        same = currents[nb] == goals[:, None]
        # drop the goal itself where it is among the currents (it is the self pair)
        nb = np.where(same, nb[:, ::-1], nb)[:, : max(1, k - 1)]
        return cls(goals, currents, nb, n_near, n_far)

    def draw(self, rng: np.random.Generator, self_pair: bool = True) -> tuple[Array, Array]:
        """One epoch's pairs: (current rows (P,), goal rows (P,)) as dataset row indices."""
        G = len(self.goals)
        pick = rng.integers(0, self.neighbours.shape[1], size=(G, self.n_near))
        near = self.currents[np.take_along_axis(self.neighbours, pick, axis=1)]
        far = self.currents[rng.integers(0, len(self.currents), size=(G, self.n_far))]
        cols = [near, far] + ([self.goals[:, None]] if self_pair else [])
        cur = np.concatenate(cols, axis=1)
        goal = np.repeat(self.goals[:, None], cur.shape[1], axis=1)
        return cur.ravel(), goal.ravel()


def split_rows(n: int, seed: int, val: float = 0.1, test: float = 0.1) -> dict[str, np.ndarray]:
    """Seeded random split of row indices 0..n-1 into train / val / test (sorted)."""
    perm = np.random.default_rng(seed).permutation(n)
    n_test, n_val = round(test * n), round(val * n)
    return {
        "test": np.sort(perm[:n_test]),
        "val": np.sort(perm[n_test : n_test + n_val]),
        "train": np.sort(perm[n_test + n_val :]),
    }
