"""The compiled hybrid-arm IK: it reaches reachable targets, and reports its errors truly."""

import numpy as np

from hyreach import DEFAULT_ARM, tip_pose
from hyreach.ik import solve_ik
from workers.planning.problem import HOME


def test_ik_reaches_reachable_targets_and_reports_true_errors():
    rng = np.random.default_rng(2)
    lower = np.r_[np.asarray(HOME[:6]) - 1.5, np.zeros(3)]
    upper = np.r_[np.asarray(HOME[:6]) + 1.5, np.full(3, DEFAULT_ARM.soft.pressure_max)]
    reached = 0
    for _ in range(20):
        target = lower + rng.random(9) * (upper - lower)
        T = tip_pose(target[None], DEFAULT_ARM)[0]
        seeds = np.clip(
            target + rng.normal(0, 0.3, (6, 9)) * np.r_[np.ones(6), [30] * 3], lower, upper
        )
        u, pe, ae = solve_ik(DEFAULT_ARM, T[:3, 3], T[:3, 2], seeds, lower, upper)
        assert np.all((u >= lower) & (u <= upper))
        got = tip_pose(u, DEFAULT_ARM)
        np.testing.assert_allclose(pe, np.linalg.norm(got[:, :3, 3] - T[:3, 3], axis=1), atol=1e-9)
        cos = np.clip(got[:, :3, 2] @ T[:3, 2], -1, 1)
        np.testing.assert_allclose(ae, np.arccos(cos), atol=1e-6)
        reached += bool((pe < 1e-3).any() and (ae[pe < 1e-3] < 0.01).any())
    assert reached >= 18
