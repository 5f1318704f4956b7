"""Adversarial network outputs (NaN, inf, huge, malformed) never reach the arm unclipped or
faster than the rate limits; the executor keeps going and reports it. Commands that make the
arm collide with itself are refused before it moves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.arm_description import DEFAULT_ARM
from hyreach.errors import SelfCollisionError
from hyreach.se3 import transform
from hyreach.self_collision import SelfCollision
from hyreach.state import ActuationReport, BackendInfo, JointState, TipPose
from workers.control.executor import Executor, ExecutorConfig
from workers.control.safety import RateLimits, SafetyFilter

LOWER, UPPER = DEFAULT_ARM.actuation_lower, DEFAULT_ARM.actuation_upper
HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
RATE = RateLimits(max_joint_step=0.2, max_pressure_step=25.0)
STEP = RATE.vector()
SC = SelfCollision(DEFAULT_ARM)
# the wrist folded back so that the bent soft segment lies across the forearm
FOLD = np.array([2.614, -2.106, 2.339, 0.244, -2.323, 1.185, 27.905, 37.305, 96.909])
WIDE = RateLimits(max_joint_step=10.0, max_pressure_step=200.0)  # no rate limit in effect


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


def test_filter_refuses_a_self_colliding_command_naming_the_parts():
    f = SafetyFilter(LOWER, UPPER, WIDE, self_collision=SC)
    assert "forearm and soft segment" in f.self_collision_of(FOLD)
    d = np.zeros(9)
    d[4] = 1.3  # wrist 2: the fold undone either way
    a, b = FOLD - d, FOLD + d
    assert f.self_collision_of(a) == "" and f.self_collision_of(b) == ""
    cmd = f(FOLD, a)
    assert cmd.refused.startswith("self-collision") and not cmd.rejected
    np.testing.assert_array_equal(cmd.applied, a)  # held
    assert "refused, previous command held: self-collision" in cmd.describe()
    through = f(b, a)  # both ends clear, the way between folds the arm
    assert "on the way" in through.refused
    np.testing.assert_array_equal(through.applied, a)
    fine = f(HOME, HOME)
    assert fine.refused == "" and np.array_equal(fine.applied, HOME)
    # without the model nothing is refused (as before)
    assert SafetyFilter(LOWER, UPPER, WIDE)(FOLD, a).refused == ""


def test_executor_refuses_a_self_colliding_plan_before_it_moves():
    arm = _StubArm()
    cfg = ExecutorConfig(rate=RATE, clip_to_training_range=False)
    ex = Executor(arm, _AdversarialPolicy(), cfg)  # type: ignore[arg-type]
    goal = transform(p=np.array([0.9, -0.1, 0.3]))
    with pytest.raises(SelfCollisionError, match=r"planned configuration 1 of 2 .*forearm"):
        ex.run([goal, goal], actuations=np.stack([HOME, FOLD]))
    assert arm.sent == []  # nothing moved


class _FoldingPolicy:
    """Always asks for the folded configuration."""

    output_range = (LOWER, UPPER)

    def predict(self, T_cur, T_goal):
        return FOLD.copy()


def test_executor_holds_the_arm_when_the_network_asks_for_a_fold():
    arm = _StubArm()
    cfg = ExecutorConfig(max_steps=5, rate=WIDE, clip_to_training_range=False)
    ex = Executor(arm, _FoldingPolicy(), cfg)  # type: ignore[arg-type]
    result = ex.run([transform(p=np.array([0.9, -0.1, 0.3]))])
    w = result.waypoints[0]
    assert w.refused == 5 and not result.reached
    assert all(np.array_equal(u, HOME) for u in arm.sent)  # held where it was
    assert all("self-collision" in s.note for s in w.trace)
