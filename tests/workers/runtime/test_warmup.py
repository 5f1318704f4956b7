"""The warm-up runs every kind's real code path on its synthetic problem: each warmer
completes (a plan is found, a grid is built), and it covers each kernel module's dispatchers."""

from __future__ import annotations

import numba
import pytest

from workers.runtime import warmup


@pytest.mark.parametrize("kind", ["planning", "perception", "control", "gateway"])
def test_each_kind_warms_without_error(kind: str) -> None:
    assert warmup.warm(kind) >= 0.0


def test_the_warm_plan_is_a_real_plan() -> None:
    """The planning warmer's problem is solvable (a failed plan would skip the search and
    shortcut kernels)."""
    import numpy as np

    from hyreach.approach import approach_candidates
    from workers.planning.messages import decode_reply, encode_request
    from workers.planning.problem import PlannerSettings
    from workers.planning.worker import PlanningService

    grid = warmup._grid()
    cands = approach_candidates(
        grid, np.array([0.6, -0.1, 0.1]), 0.03, towards=np.array([0.3, 0, 0.5])
    )
    s = PlannerSettings(seed=0, time_budget=5.0, max_iterations=400)
    plan = decode_reply(PlanningService().plan(encode_request(grid, warmup._home(), cands, s)))
    assert plan.n_waypoints >= 2


ENTRIES = [  # the kernels Python code calls (the others compile inside these)
    "hyreach.ik_kernel.dls_solve",
    "hyreach.self_collision._polylines",
    "hyreach.self_collision._batch",
    "hyreach.self_collision._all_pairs",
    "workers.planning.kernels.check_batch",
    "workers.planning.kernels.check_edges",
    "workers.planning.kernels.field_at",
    "workers.perception.grid_builder._march",
    "workers.perception.grid_builder._free_balls",
    "workers.perception.grid_builder._unseen_to_free",
]


def test_every_entry_kernel_is_compiled_by_the_warm_up() -> None:
    """After `warm("all")` each entry kernel has a compiled signature: none is left for a
    reach to compile (checked on a cold cache by a whole reach adding no cache file)."""
    import importlib

    warmup.warm("all")
    cold = []
    for path in ENTRIES:
        mod, name = path.rsplit(".", 1)
        fn = getattr(importlib.import_module(mod), name)
        assert isinstance(fn, numba.core.registry.CPUDispatcher), path
        if not fn.signatures:
            cold.append(path)
    assert not cold, f"not compiled by the warm-up: {cold}"
