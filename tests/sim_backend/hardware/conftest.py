"""Fixtures: an emulated rig per test (faults injected into one never leak into another) and a
HardwareArm factory reset in the "open" scene."""

import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from sim_backend.hardware.arm import HardwareArm
from sim_backend.hardware.emulators import EmulatedRig

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture
def rig() -> Iterator[EmulatedRig]:
    with EmulatedRig() as r:
        yield r


@pytest.fixture
def make_arm(rig: EmulatedRig) -> Iterator[Callable[..., HardwareArm]]:
    arms: list[HardwareArm] = []

    def make(**safety: object) -> HardwareArm:
        arm = HardwareArm(rig.config(**safety))
        arms.append(arm)
        arm.reset("open")
        return arm

    yield make
    for arm in arms:
        arm.close()


def _wait_for(cond: Callable[[], object], timeout_s: float = 5.0) -> None:
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"condition not met within {timeout_s} s")
        time.sleep(0.005)


@pytest.fixture
def wait_for() -> Callable[..., None]:
    """Poll a condition until it is truthy (generous timeouts: the CI machine is noisy)."""
    return _wait_for


@pytest.fixture
def home() -> np.ndarray:
    """The contract suite's home actuation (9,)."""
    return HOME.copy()
