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


def test_an_upright_objects_region_goals_keep_the_stand_off_from_its_cylinder():
    """A mug (horizontal radius 3.5 cm, half height 5 cm): from above the goal is over its
    top face, not on the sphere of its horizontal radius (1.5 cm inside the mug); every goal
    keeps the candidate's stand-off from the cylinder along its own ray."""
    from hyreach.goals import object_extent

    r, hh, standoff = 0.035, 0.05, 0.01
    side = np.array([-1.0, 0.0, 0.0])
    cand = GoalCandidate(
        position=tuple(np.asarray(C) + (r + standoff) * side),
        approach=tuple(-side),
        target=C,
        target_radius=r,
        target_half_height=hh,
    )
    goals, _ = region_goals([cand])
    assert goals
    for g in goals:
        out = np.asarray(g.position) - np.asarray(C)
        d = out / np.linalg.norm(out)
        assert abs(np.linalg.norm(out) - (object_extent(d, r, hh)[0] + standoff)) < 1e-9
        depth = min(r - np.hypot(out[0], out[1]), hh - abs(out[2]))
        assert depth < 0  # outside the cylinder
    top = max(goals, key=lambda g: -g.approach[2])
    assert top.position[2] - C[2] >= hh + standoff * 0.9 * -top.approach[2]


def test_a_direction_a_little_off_a_candidates_is_a_goal_of_its_own():
    """A candidate's search tilts its tangent at its own tip position; the tip placed 10-25
    degrees round the object is another goal, and the region keeps it."""
    cand = _cand((-1, 0, 0.2))
    goals, _ = region_goals([cand])
    cos = np.array([np.dot(g.approach, cand.approach) for g in goals])
    assert np.any((cos > np.cos(np.radians(25))) & (cos <= MIN_SEPARATION))
