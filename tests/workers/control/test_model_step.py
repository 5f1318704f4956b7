"""The model's local inverse: its Jacobian is the model's, a step closes a small error in the
model, and the executor's refinement with it ends on the goal where the network was not
trained (the simulated arm, scored from truth)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from workers.control.executor import Executor, ExecutorConfig
from workers.control.guarded import GuardedApproach
from workers.control.model_step import model_jacobian, model_step
from workers.control.policy import Pose2ActPolicy

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
# the final configuration of a clutter reach: wrist_1 and wrist_3 far outside the sweep
OUTSIDE = np.array([2.887, -0.593, 1.582, -4.024, -1.918, -1.269, 47.1, 68.9, 0.0])

postures = st.lists(st.floats(-0.3, 0.3), min_size=9, max_size=9).map(
    lambda d: OUTSIDE + np.array(d) * np.r_[[1.0] * 6, [60.0] * 3]
)


@settings(max_examples=25, deadline=None)
@given(postures)
def test_jacobian_predicts_the_model_tip_motion(u):
    u[6:] = np.clip(u[6:], 0.0, 100.0)
    dq = np.r_[np.full(6, 2e-3), np.zeros(3)]
    dp = tip_pose(u + dq, DEFAULT_ARM)[0, :3, 3] - tip_pose(u, DEFAULT_ARM)[0, :3, 3]
    predicted = model_jacobian(u, DEFAULT_ARM)[:3] @ dq[:6]
    assert np.linalg.norm(dp - predicted) < 0.05 * np.linalg.norm(dp) + 1e-5


@settings(max_examples=25, deadline=None)
@given(postures, st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3))
def test_one_step_closes_most_of_a_small_error_and_keeps_pressures(u, e):
    u[6:] = np.clip(u[6:], 0.0, 100.0)
    e = np.array(e)
    p0 = tip_pose(u, DEFAULT_ARM)[0, :3, 3]
    du = model_step(u, e, DEFAULT_ARM)
    assert np.all(du[6:] == 0.0)
    after = np.linalg.norm(p0 + e - tip_pose(u + du, DEFAULT_ARM)[0, :3, 3])
    assert after < 0.25 * np.linalg.norm(e) + 2e-4


def test_refinement_outside_the_training_range_ends_on_the_goal(arm):
    """The planned configuration lies outside the network's training box: under `auto` the
    refinement uses the model and the true tip ends within 3 mm of the planned tip pose; the
    network's own differences there leave it farther (measured: 2.7 cm on this posture)."""
    policy = Pose2ActPolicy.load()
    lo, hi = policy.output_range
    assert not (np.all(lo <= OUTSIDE) and np.all(hi >= OUTSIDE))
    path = HOME + np.linspace(0.0, 1.0, 5)[1:, None] * (OUTSIDE - HOME)
    goal = tip_pose(OUTSIDE, DEFAULT_ARM)[0]
    errors = {}
    for mode in ("auto", "network"):
        arm.actuate(HOME)
        cfg = ExecutorConfig(refine=mode, approach=GuardedApproach(depth_m=0.0))
        ex = Executor(arm, policy, cfg)
        assert ex.refines_with_network(OUTSIDE) == (mode == "network")
        ex.run(list(tip_pose(path, DEFAULT_ARM)), actuations=path)
        errors[mode] = float(np.linalg.norm(arm.truth.true_tip_pose()[:3, 3] - goal[:3, 3]))
    assert errors["auto"] < 0.003, errors
    assert errors["auto"] < errors["network"], errors
