"""EVALUATION ONLY: a goal configuration that puts the tip at a goal object, found without the
planner, to capture Img2Act's goal image (the paper's baseline is given a goal image; this is
the operator's "here is what the goal looks like").

It uses the simulator's truth: the goal object's true shape and a ground-truth occupancy grid
(for approach directions), then the model IK of `hyreach.ik` from seeds spread over
the network's operating box, and checks each solution on the simulated arm (settled, no
contact except with the goal itself, tip within `max_surface_m` of the goal's surface). Never
use it in a method's own pipeline."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hyreach.se3 import Array

TOWARDS = np.array([0.3, 0.0, 0.5])  # approach from the arm's side and above, as bench/eval


@dataclass(frozen=True)
class GoalConfig:
    """`actuation` (9,) checked on the arm; `surface_m` the true tip-to-surface distance there."""

    actuation: Array
    surface_m: float
    candidate: int


def goal_configuration_by_ik(
    arm: Any,
    goal: str,
    box_lower: Array,
    box_upper: Array,
    home: Array,
    n_seeds: int = 48,
    seed: int = 0,
    max_surface_m: float = 0.02,
    tries_per_candidate: int = 3,
) -> GoalConfig | None:
    """The best checked configuration for goal object `goal` in `arm`'s current scene (the
    arm is left at it; reset the scene before a trial), or None. `box_lower`/`box_upper` (9,)
    bound the search (Img2Act can only command its output range)."""
    from hyreach.approach import approach_candidates
    from hyreach.ik import solve_ik
    from hyreach.primitive_sdf import bounding_box
    from sim_backend.ground_truth_grid import ground_truth_grid

    inst = arm.scene_instance
    lo, hi = bounding_box(inst.goal(goal).shape)
    cands = approach_candidates(
        ground_truth_grid(inst), (lo + hi) / 2, float(np.max(hi - lo) / 2), towards=TOWARDS
    )
    info = arm.describe()
    lower = np.maximum(info.lower, box_lower)
    upper = np.minimum(info.upper, box_upper)
    rng = np.random.default_rng(seed)
    seeds = np.vstack([np.clip(home, lower, upper), rng.uniform(lower, upper, (n_seeds - 1, 9))])
    scale = upper - lower
    best: GoalConfig | None = None
    for ci, cand in enumerate(cands[:4]):
        u, pe, ae = solve_ik(arm.arm, np.asarray(cand.position), np.asarray(cand.approach),
                             seeds, lower, upper)  # fmt: skip
        ok = (pe <= 0.01) & (ae <= 0.35)
        order = np.argsort(np.linalg.norm((u[ok] - home) / scale, axis=1))
        for sol in u[ok][order][:tries_per_candidate]:
            rep = arm.actuate(sol)
            c = arm.truth.contacts()
            if not rep.settled or c.rigid or (set(c.soft) - {goal}):
                continue
            d = float(arm.truth.snapshot(goal).surface_distance_m)
            if d <= max_surface_m and (best is None or d < best.surface_m):
                best = GoalConfig(rep.applied.copy(), d, ci)
        if best is not None:
            break
    if best is not None:
        arm.actuate(best.actuation)
    return best
