"""SafeMoves keeps the arm clear of itself: a folded pose, a move through one, and a pose
nearer to a collision than the exploration margin are refused."""

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.self_collision import HOME, SelfCollision
from workers.perception.safe_moves import SELF_MARGIN, SafeMoves

ARM = DEFAULT_ARM
# the wrist folded back so that the bent soft segment lies across the forearm
FOLD = np.array([2.614, -2.106, 2.339, 0.244, -2.323, 1.185, 27.905, 37.305, 96.909])


def _around_the_fold(safe: SafeMoves) -> tuple[np.ndarray, np.ndarray]:
    """Two clear poses on either side of FOLD along wrist 2 (the nearest pair)."""
    for step in np.linspace(0.1, 2.0, 20):
        d = np.zeros(9)
        d[4] = step
        if safe.pose(FOLD - d) and safe.pose(FOLD + d):
            return FOLD - d, FOLD + d
    raise AssertionError("no clear poses around the fold")


def test_a_self_colliding_pose_and_a_move_through_one_are_refused():
    safe = SafeMoves(None, ARM)
    assert safe.pose(np.asarray(HOME))
    assert not safe.pose(FOLD)
    a, b = _around_the_fold(safe)
    assert not safe.leg(a, b)
    assert safe.route(a, b) is None  # the straight line itself folds the arm
    assert not safe.move(a, b)


def test_exploration_keeps_a_margin_from_self_collision():
    safe = SafeMoves(None, ARM)
    sc = SelfCollision(ARM)
    a, _ = _around_the_fold(safe)
    line = a + np.linspace(0.0, 1.0, 400)[:, None] * (FOLD - a)
    c = sc.check(line).clearance
    near = np.flatnonzero((c > 0) & (c < SELF_MARGIN))
    assert len(near)  # close, but not touching
    assert not safe.clear(line[near]).any()
    assert safe.clear(line[c > SELF_MARGIN + 1e-3][:1]).all()
