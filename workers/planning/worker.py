"""The planning worker: serves `plan` on zenoh (`hyreach/planning/<id>/plan`), announcing
itself as `hyreach/workers/planning/<id>`. It keeps the distance fields of the last few grids,
so replanning on the same grid skips their setup.

Topics (see docs/ZENOH.md): request `plan_request` (body PlanRequest, array grid_states),
reply `plan_reply` (body PlanReply, arrays waypoints, tip_poses, rigid_hits, soft_hits); a
failed plan is a normal reply with ok = false and a reason code; a malformed request is an
error reply with code bad_request.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
import zenoh
from pydantic import ValidationError

from hyreach.arm_description import DEFAULT_ARM, ArmDescription
from hyreach.occupancy import OccupancyGrid
from hyreach.wire import WireError
from workers.planning.messages import decode_request, encode_reply
from workers.planning.planner import plan_path
from workers.planning.problem import PlanningError
from workers.runtime.node import WorkerNode

KIND = "planning"
GRID_CACHE = 4


class PlanningService:
    """The `plan` handler, independent of zenoh (tested with scripted messages)."""

    def __init__(self, arm: ArmDescription = DEFAULT_ARM) -> None:
        self.arm = arm
        self._grids: OrderedDict[str, OccupancyGrid] = OrderedDict()

    def _cached(self, grid: OccupancyGrid) -> OccupancyGrid:
        h = hashlib.sha1(grid.states.tobytes())
        h.update(np.asarray(grid.origin).tobytes())
        h.update(np.float64(grid.voxel).tobytes())
        key = h.hexdigest()
        if key in self._grids:
            self._grids.move_to_end(key)
            return self._grids[key]
        self._grids[key] = grid
        while len(self._grids) > GRID_CACHE:
            self._grids.popitem(last=False)
        return grid

    def plan(self, data: bytes) -> bytes:
        try:
            req, grid = decode_request(data)
        except ValidationError as exc:
            raise WireError(
                f"invalid plan request: {exc.errors()[0]['loc']}: {exc.errors()[0]['msg']}"
            ) from None
        try:
            plan = plan_path(
                self._cached(grid), self.arm, np.asarray(req.start), req.candidates, req.settings
            )
        except PlanningError as exc:
            return encode_reply(None, exc)
        return encode_reply(plan)


def serve(session: zenoh.Session, worker_id: str, arm: ArmDescription = DEFAULT_ARM) -> WorkerNode:
    """Start serving on `session`; returns the node (call `.close()` to stop)."""
    service = PlanningService(arm)
    return WorkerNode(session, KIND, worker_id, {"plan": service.plan})
