"""Adversarial network outputs (NaN, inf, huge, malformed) never reach the arm unclipped or
faster than the rate limits; the executor keeps going and reports it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.arm_description import DEFAULT_ARM
from hyreach.se3 import transform
from hyreach.state import ActuationReport, BackendInfo, JointState, TipPose
from workers.control.executor import Executor, ExecutorConfig
from workers.control.safety import RateLimits, SafetyFilter

LOWER, UPPER = DEFAULT_ARM.actuation_lower, DEFAULT_ARM.actuation_upper
HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
RATE = RateLimits(max_joint_step=0.2, max_pressure_step=25.0)
STEP = RATE.vector()


def _ok(u, prev, lo=LOWER, hi=UPPER):
    return (
        np.all(np.isfinite(u))
        and np.all(u >= lo)
        and np.all(u <= hi)
        and np.all(np.abs(u - prev) <= STEP + 1e-9)
    )


@pytest.mark.parametrize(
    "bad", [np.full(9, np.nan), np.r_[np.ones(8), np.inf], np.full(9, -1e300), None, "x", [1, 2]]
)
def test_filter_rejects_or_bounds_bad_predictions(bad):
    cmd = SafetyFilter(LOWER, UPPER, RATE)(bad, HOME)
    assert _ok(cmd.applied, HOME)
    if bad is None or isinstance(bad, str | list) or not np.all(np.isfinite(bad)):
        assert cmd.rejected and np.array_equal(cmd.applied, HOME)
        assert "rejected" in cmd.describe()


def test_huge_values_are_clipped_into_the_box_and_rate_limited():
    box_lo, box_hi = HOME - 0.5, HOME + 0.5
    box_lo[6:], box_hi[6:] = 0.0, 60.0
    f = SafetyFilter(LOWER, UPPER, RATE, box_lo, box_hi)
    cmd = f(np.full(9, 1e9), HOME)
    assert cmd.clipped.all() and cmd.rate_limited.all()
    np.testing.assert_allclose(cmd.applied, HOME + STEP)
    u = HOME
    for _ in range(40):
        u = f(np.full(9, 1e9), u).applied
    np.testing.assert_allclose(u, box_hi)  # converges to the box edge, never past it


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=9, max_size=9))
def test_any_prediction_is_safe(values):
    assert _ok(SafetyFilter(LOWER, UPPER, RATE)(np.array(values), HOME).applied, HOME)


class _StubArm:
    """A kinematic stand-in: the tip sits at 0.1 * (first three actuations)."""

    arm = DEFAULT_ARM

    def __init__(self) -> None:
        self.u = HOME.copy()
        self.sent: list[np.ndarray] = []

    def describe(self) -> BackendInfo:
        return BackendInfo("stub", frozenset(), LOWER.copy(), UPPER.copy())

    def _pose(self) -> TipPose:
        return TipPose(transform(p=0.1 * self.u[:3]), 0.0)

    def read_pose(self) -> TipPose:
        return self._pose()

    def joint_state(self) -> JointState:
        return JointState(self.u[:6].copy(), np.zeros(6), self.u[6:].copy())

    def actuate(self, u):
        self.sent.append(np.asarray(u, float).copy())
        self.u = np.asarray(u, float).copy()
        z = np.zeros(9, bool)
        return ActuationReport(self.u, self.u, z, self._pose(), True, 1, 0.001)

    def stop(self) -> None:
        pass


class _AdversarialPolicy:
    """Cycles through NaN, inf, huge, negative huge and an exception."""

    output_range = (LOWER, UPPER)

    def __init__(self) -> None:
        self.k = 0

    def predict(self, T_cur, T_goal):
        self.k += 1
        outs = [np.full(9, np.nan), np.full(9, np.inf), np.full(9, 1e12), np.full(9, -1e12)]
        if self.k % 5 == 0:
            raise RuntimeError("network blew up")
        return outs[self.k % 4]


def test_executor_never_sends_unsafe_commands():
    arm = _StubArm()
    cfg = ExecutorConfig(max_steps=12, rate=RATE, clip_to_training_range=False)
    ex = Executor(arm, _AdversarialPolicy(), cfg)  # type: ignore[arg-type]
    goal = transform(p=np.array([0.9, -0.1, 0.3]))
    result = ex.run([goal])
    assert len(arm.sent) == 12 and not result.reached
    prev = HOME
    for u in arm.sent:
        assert _ok(u, prev)
        prev = u
    w = result.waypoints[0]
    assert w.rejected >= 6 and w.steps == 12 and np.isfinite(w.position_error_m)
