"""Compile the numba kernels before anyone waits on them.

The kernels (`hyreach.ik_kernel`, `hyreach.cc_kernels`, `hyreach.self_collision`,
`workers.planning.kernels`, `workers.perception.grid_builder`) compile on first use and cache
the machine code next to their modules (`cache=True`); a process finding the cache loads it in
milliseconds. Compiling them cold takes tens of seconds on a 2-core machine: without this, a
newcomer's first reach pays it inside a stage timeout. `make setup` (scripts/bootstrap.sh)
runs `python -m workers.runtime.warmup`; each worker kind also warms its own kernels at start,
before it declares itself live (`warm(kind)`), which costs a cache load when the cache is there.
Every call below runs the real code path on a small synthetic problem (no simulator)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from hyreach.arm_description import DEFAULT_ARM
from hyreach.occupancy import FREE, OCCUPIED, OccupancyGrid
from hyreach.self_collision import SelfCollision
from hyreach.state import CameraView


def _home() -> np.ndarray:
    from workers.planning.problem import HOME

    return np.asarray(HOME, float)


def _grid() -> OccupancyGrid:
    """A coarse (2 cm) grid over a small workspace: a table top and one box, free elsewhere."""
    grid = OccupancyGrid.empty(np.array([-0.3, -0.5, -0.04]), np.array([1.0, 0.5, 0.7]), 0.02, FREE)
    states = grid.states.copy()
    states[:, :, :2] = OCCUPIED  # the table, up to z = 0
    i, j, _ = grid.index(np.array([[0.75, 0.15, 0.05]]))[0][0]
    states[i - 2 : i + 2, j - 2 : j + 2, 2:8] = OCCUPIED
    return OccupancyGrid(states, grid.origin, grid.voxel)


def warm_self_collision() -> None:
    """The self-collision capsules (the gateway's safe moves, the control safety filter)."""
    SelfCollision(DEFAULT_ARM).check(_home()[None])


def warm_planning() -> None:
    """A whole `plan` request through the planning worker's own handler: goal search (model
    IK), the edge and batch checks, shortcutting."""
    from hyreach.approach import approach_candidates
    from workers.planning.messages import decode_reply, encode_request
    from workers.planning.problem import PlannerSettings
    from workers.planning.worker import PlanningService

    grid = _grid()
    goal = np.array([0.6, -0.1, 0.1])
    cands = approach_candidates(grid, goal, 0.03, towards=np.array([0.3, 0.0, 0.5]))
    settings = PlannerSettings(seed=0, time_budget=5.0, max_iterations=400)
    decode_reply(PlanningService().plan(encode_request(grid, _home(), cands, settings)))


def warm_guard() -> None:
    """The control worker's grid guard: a move checked as the model has it (certified edges)
    and with the soft segment displaced by a sensed offset (`MotionGuard.clear`)."""
    from workers.control.motion_guard import GuardSpec, MotionGuard

    grid = _grid()
    spec = GuardSpec(origin=tuple(grid.origin), voxel=grid.voxel)
    guard = MotionGuard.build(spec, grid.states, DEFAULT_ARM)
    u = _home()
    guard.clear(u, u + 0.01)
    guard.clear(u, u + 0.01, np.array([0.0, 0.0, -0.01]))


def warm_perception() -> None:
    """The occupancy grid builder (ray carving, the arm's body along its visited path) on one
    synthetic view of a plane of points."""
    from workers.perception.cloud import PointCloud
    from workers.perception.grid_builder import GridSettings, build_grid

    cam = DEFAULT_ARM.camera
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # looking down
    T[:3, 3] = [0.5, 0.0, 0.5]
    view = CameraView(
        np.zeros((cam.height, cam.width, 3), np.uint8), T, np.asarray(cam.K, float), 0.0
    )
    xs, ys = np.meshgrid(np.linspace(0.35, 0.65, 40), np.linspace(-0.15, 0.15, 40))
    pts = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    cloud = PointCloud(pts, np.zeros((len(pts), 3), np.uint8), np.ones(len(pts)))
    build_grid(cloud, [view], GridSettings(), visited=_home()[None], arm=DEFAULT_ARM)


WARMERS: dict[str, tuple[Callable[[], None], ...]] = {
    "planning": (warm_self_collision, warm_planning),
    "perception": (warm_self_collision, warm_perception),
    "control": (warm_self_collision, warm_guard),
    "gateway": (warm_self_collision,),
}


def warm(kind: str) -> float:
    """Run `kind`'s warmers (every kind's for "all"); seconds taken."""
    t0 = time.perf_counter()
    done: set[Callable[[], None]] = set()
    for k, fns in WARMERS.items():
        if kind in (k, "all"):
            for fn in fns:
                if fn not in done:
                    fn()
                    done.add(fn)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--kind", default="all", choices=["all", *WARMERS])
    args = ap.parse_args()
    print(f"warm-up ({args.kind}): {warm(args.kind):.1f} s")


if __name__ == "__main__":
    main()
