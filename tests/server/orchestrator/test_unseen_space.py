"""Space no camera view covered counts as free only under the operator guarantee: by default
for the simulated arms (their workspace outside the scene is known clear), never by default
for the hardware arm; the request's `operator_guarantee` overrides either way."""

from __future__ import annotations

import pytest

from server.orchestrator.reach import unseen_is_free
from server.schemas import ReachOptions
from sim_backend.hardware.arm import KIND as HARDWARE
from sim_backend.planar.backend import KIND as PLANAR


@pytest.mark.parametrize("kind", ["pybullet", "rigid-only", PLANAR])
def test_a_simulated_arm_counts_unseen_space_free_by_default(kind: str) -> None:
    assert unseen_is_free(kind, ReachOptions().operator_guarantee)
    assert not unseen_is_free(kind, False)


def test_the_hardware_arm_keeps_unseen_space_unknown_by_default() -> None:
    assert ReachOptions().operator_guarantee is None
    assert not unseen_is_free(HARDWARE, ReachOptions().operator_guarantee)
    assert not unseen_is_free("some-new-arm", None)  # anything not known simulated
    assert unseen_is_free(HARDWARE, True)  # only when the operator says so
