"""The goal as a region: the same stand-off from every direction, none from below, none
repeating a candidate's, one set per goal object."""

import numpy as np

from hyreach.goals import GoalCandidate
from workers.planning.goal_region import MIN_SEPARATION, region_goals

C = (0.7, 0.0, 0.15)


def _cand(d, gap=0.042):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return GoalCandidate(
        position=tuple(np.asarray(C) + gap * d), approach=tuple(-d), target=C, target_radius=0.032
    )


def test_region_goals_keep_the_stand_off_and_skip_the_candidates_directions():
    cands = [_cand((-1, 0, 0.2)), _cand((0, -1, 0.3))]
    goals, parent = region_goals(cands)
    assert len(goals) > 20 and set(parent) == {0}  # one object: one set, from its first
    for g in goals:
        out = np.asarray(g.position) - np.asarray(C)
        assert abs(np.linalg.norm(out) - 0.042) < 1e-9
        assert np.allclose(-out / np.linalg.norm(out), g.approach)
        assert out[2] / np.linalg.norm(out) > -0.2  # not from below
        for c in cands:
            assert np.dot(g.approach, c.approach) <= MIN_SEPARATION
        assert g.target == C and g.position_tolerance == cands[0].position_tolerance


def test_candidates_without_an_object_give_no_region():
    bare = GoalCandidate(position=(0.6, 0.0, 0.2), approach=(1.0, 0.0, 0.0))
    assert region_goals([bare]) == ([], [])
