"""What the closed loop may command beyond the planned configurations.

The planner certified its configurations and the edges between them on the grid perception
built. The refinement on the last waypoint and the guarded approach command other
configurations: the learned controller's corrections and the rigid joints' jog. Each such
move is checked before it is sent, with the planner's own checker on the same grid: the rigid
links strictly clear, the soft segment within tau, the goal object carved as the planner carves
it (the tip is meant to reach it). A move that is not clear is not sent; the closed loop holds
where it is. The closed loop knows where the tip is (the pose sensor) and so how far the real
segment sits from its model there; its moves are judged with the segment displaced by that
(`MotionGuard.clear`'s `shift`): a segment that sags 1.8 cm below a model brushing leaves is
not in the leaves, and correcting the sag brings it back to the planned, certified shape.
(Measured on the development split: a refinement that drifted 0.15 rad per joint from the
planned end drove a rigid link into the crate, 16 rigid contacts, the tip 21 cm off.)

`GuardSpec` is the part of the control worker's `execute` message that carries it (the grid's
states travel as the array `grid_states`); the orchestrator builds it, the worker reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hyreach.arm_description import ArmDescription
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker

EDGE_SAMPLES = 16  # configurations checked along a move where the edge is not certified whole
SAMPLE_STEP_M = 0.001  # m: the farthest any point of the arm moves between two checks


class GuardSpec(BaseModel):
    """The grid's frame (`origin` (3,) m, `voxel` m), the job's `method` and `tau`, and the goal
    object's perceived centre `target` (3,) m and `target_radius` m (carved as the planner
    carves it, with its `carve_margin` m)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    origin: tuple[float, float, float]
    voxel: float = Field(gt=0, le=0.2)
    method: Literal["ours", "no-shape", "rigid-only"] = "ours"
    tau: int = Field(6, ge=0, le=50)
    target: tuple[float, float, float] | None = None
    target_radius: float = Field(0.0, ge=0, le=1.0)
    carve_margin: float = Field(0.02, ge=0, le=0.05)


@dataclass
class MotionGuard:
    """Whether a commanded move keeps the planner's needs in perception's grid."""

    checker: FeasibilityChecker

    @classmethod
    def build(cls, spec: GuardSpec, states: np.ndarray, arm: ArmDescription) -> MotionGuard:
        """The guard for the grid `states` (X, Y, Z) uint8 in the frame of `spec`."""
        from workers.planning.planner import make_checker
        from workers.planning.problem import PlannerSettings

        grid = OccupancyGrid(np.asarray(states, np.uint8), np.asarray(spec.origin), spec.voxel)
        settings = PlannerSettings(method=spec.method, tau=spec.tau)
        carve = (
            []
            if spec.target is None
            else [
                (
                    np.asarray(spec.target, float),
                    spec.target_radius + spec.carve_margin,
                    spec.target_radius,
                )
            ]
        )
        return cls(make_checker(grid, arm, settings, carve))

    def clear(self, u_from: Array, u_to: Array, shift: Array | None = None) -> bool:
        """Whether the straight move from actuations `u_from` to `u_to` (9,) is feasible.

        Without `shift`, the model's move is checked as the planner checks an edge (certified:
        every need plus the motion margin at its checked configurations). With `shift` (3,) m,
        the sensed tip less the model's tip at `u_from` (world frame), the soft segment is
        judged where that puts it (`FeasibilityChecker.check_displaced`), the rigid links and
        self-collision as the model has them, at configurations so close along the move that no
        point of the arm moves more than `SAMPLE_STEP_M` between two (at least `EDGE_SAMPLES`
        + 1, both ends included), each against the needs without the motion margin: the margin
        is what lets an edge's checks hold between its samples, and these are that dense. (A
        planned end configuration keeps the margin and often no more: with it, a correction of
        a few milliradians put a rigid sample under its need.)"""
        a, b = np.asarray(u_from, float), np.asarray(u_to, float)
        if shift is None:
            ok, _ = self.checker.edges(a[None], b[None], np.array([EDGE_SAMPLES]))
            return bool(ok[0])
        travel = float(np.abs(b - a) @ self.checker.displacement_per_unit)  # m, bound
        n = max(EDGE_SAMPLES, int(np.ceil(travel / SAMPLE_STEP_M)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        res = self.checker.check_displaced(a + t * (b - a), shift, margin=False)
        return bool(res.feasible.all())
