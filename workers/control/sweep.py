"""The data-collection sweep: which actuations the arm is driven through, in which order.

The paper "systematically increments each actuation dimension" over its range. Here the sweep
has 10 coordinates c in [0, 1]^10, laid out as a scrambled Sobol design (seeded, deterministic):
every coordinate is stratified, i.e. each of its 2^k equal bins holds the same number of points,
so every dimension is stepped through its whole range. The coordinates map to the 9 actuations:

    s        = reach_lo + (reach_hi - reach_lo) c[0]          (reach along `reach_direction`)
    q_j      = home_j + s * reach_direction_j + half_j (2 c[1 + j] - 1)   j = 0..5 (rad)
    p_i      = pressure_max c[7 + i]                                     i = 0..2 (kPa)

Why the reach coordinate: a plain +-0.5 rad box around the scenes' home actuation never takes
the tip past x = 0.72 m, but the goal objects sit at x = 0.8-0.9 m, 0.03-0.1 m above the table.
`reach_direction` is the joint-space offset from home to a posture with the tip 0.12 m above the
table centre (found once, offline, with the CC model: a design choice of the sampling domain,
never a training label). The joint ranges therefore cover the corridor from the home posture to
the goal region, +- `half_width` around it. The points are visited in a greedy nearest-neighbour
order (in normalised coordinates) so that consecutive moves are short and settle fast.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.stats import qmc

from hyreach.arm_description import N_ACTUATIONS, N_JOINTS
from hyreach.se3 import Array

SCENE_HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0)
REACH_DIRECTION = (0.30, 1.10, -0.95, 0.50, -0.36, 0.0)
N_COORDS = 1 + N_JOINTS + 3


class SweepSpec(BaseModel):
    """The collection sweep; all angles rad, pressures kPa."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    n_samples: int = Field(9536, gt=0, description="the paper collected 9536")
    seed: int = 0
    home: tuple[float, ...] = SCENE_HOME
    reach_direction: tuple[float, ...] = REACH_DIRECTION
    reach_lo: float = -0.1
    reach_hi: float = 1.1
    half_width: tuple[float, ...] = (0.35, 0.25, 0.25, 0.25, 0.25, 0.3)
    pressure_max: float = Field(100.0, gt=0)
    order: str = Field("nearest", pattern="^(nearest|sobol)$")

    def coords(self) -> Array:
        """The design (n_samples, 10) in [0, 1], in visiting order."""
        m = max(1, int(np.ceil(np.log2(self.n_samples))))
        c = qmc.Sobol(N_COORDS, scramble=True, seed=self.seed).random_base2(m)[: self.n_samples]
        return c[_greedy_order(c)] if self.order == "nearest" else c

    def to_actuation(self, c: Array) -> Array:
        """Sweep coordinates (N, 10) -> actuations (N, 9) (rad, kPa)."""
        c = np.atleast_2d(c)
        s = self.reach_lo + (self.reach_hi - self.reach_lo) * c[:, 0]
        q = (
            np.asarray(self.home)
            + s[:, None] * np.asarray(self.reach_direction)
            + np.asarray(self.half_width) * (2.0 * c[:, 1 : 1 + N_JOINTS] - 1.0)
        )
        p = self.pressure_max * c[:, 1 + N_JOINTS :]
        return np.concatenate([q, p], axis=1)

    @cached_property
    def actuations(self) -> Array:
        """All sweep actuations (n_samples, 9), in visiting order."""
        return self.to_actuation(self.coords())

    def bounds(self) -> tuple[Array, Array]:
        """Per-actuation lower/upper (9,) the sweep can produce (the network's output range)."""
        lo = np.empty(N_ACTUATIONS)
        hi = np.empty(N_ACTUATIONS)
        d = np.asarray(self.reach_direction)
        ends = np.stack([self.reach_lo * d, self.reach_hi * d])
        lo[:N_JOINTS] = np.asarray(self.home) + ends.min(0) - np.asarray(self.half_width)
        hi[:N_JOINTS] = np.asarray(self.home) + ends.max(0) + np.asarray(self.half_width)
        lo[N_JOINTS:] = 0.0
        hi[N_JOINTS:] = self.pressure_max
        return lo, hi


def _greedy_order(c: Array) -> np.ndarray:
    """Greedy nearest-neighbour tour through the points (N, D), starting nearest the home
    posture (s = reach 0, centred deltas, zero pressure); O(N^2) but vectorised."""
    n = len(c)
    start = np.zeros(c.shape[1])
    start[1 : 1 + N_JOINTS] = 0.5
    visited = np.zeros(n, dtype=bool)
    order = np.empty(n, dtype=np.int64)
    cur = start
    for k in range(n):
        d2 = ((c - cur) ** 2).sum(axis=1)
        d2[visited] = np.inf
        i = int(np.argmin(d2))
        order[k] = i
        visited[i] = True
        cur = c[i]
    return order
