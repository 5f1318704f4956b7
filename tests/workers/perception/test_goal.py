"""Goal finding on a real perception run: the target, its candidates, absent objects."""

import numpy as np

from workers.perception.goal import NEAR_STANDOFF, TOUCH_STANDOFF, find_goal
from workers.perception.messages import AMBIGUOUS_SHARE


def test_the_named_object_is_found_and_located(open_run):
    run, truth = open_run
    r = run.reply
    assert r.found and r.target is not None
    err = np.linalg.norm(np.asarray(r.target.position) - truth["red apple"])
    assert err < 0.02
    assert r.target.n_views >= 3 and 0 < r.target.confidence <= 1
    assert r.target.bands == ("red",)  # what the close-up views look for (`sighting`)
    assert 1 <= len(r.candidates) <= 4 and len(r.touch) == len(r.candidates)
    c = np.asarray(r.target.position)
    for near, touch in zip(r.candidates, r.touch, strict=True):
        assert np.isclose(
            np.linalg.norm(np.asarray(near.position) - c), r.target.radius + NEAR_STANDOFF
        )
        assert np.isclose(
            np.linalg.norm(np.asarray(touch.position) - c), r.target.radius + TOUCH_STANDOFF
        )


def test_other_objects_in_the_same_views(open_run):
    run, truth = open_run
    for query, name in (("the blue cup", "blue mug"), ("banana", "yellow banana")):
        reply, _ = find_goal(query, run.views, run.cloud, run.grid)
        assert reply.found, query
        err = np.linalg.norm(np.asarray(reply.target.position) - truth[name])
        assert err < 0.04, (query, err)


def test_an_absent_object_yields_no_target(open_run):
    run, _ = open_run
    for query in ("the purple grape", "the giraffe", "a blue apple", "the red mug"):
        reply, _ = find_goal(query, run.views, run.cloud, run.grid)
        assert not reply.found and reply.target is None and not reply.candidates, query


def test_the_runner_up_and_the_margin_are_reported(open_run):
    run, truth = open_run
    reply, _ = find_goal("the fruit", run.views, run.cloud, run.grid)  # an apple and a banana
    assert reply.found and reply.target is not None and reply.runner_up is not None
    best, second = reply.target, reply.runner_up
    assert reply.margin is not None and reply.margin >= 0
    assert np.isclose(reply.margin, best.confidence - second.confidence, atol=1e-3)
    assert reply.ambiguous == (second.confidence >= AMBIGUOUS_SHARE * best.confidence)
    nearest = [
        min(truth, key=lambda n: np.linalg.norm(np.asarray(t.position) - truth[n]))
        for t in (best, second)
    ]
    assert set(nearest) == {"red apple", "yellow banana"}, nearest
    assert second.surface == ()


def _inside_mug_cm(p, centre, radius=0.04, half_height=0.05):
    """How deep (cm) point `p` lies inside the upright cylinder (<= 0: outside)."""
    rel = np.asarray(p) - np.asarray(centre)
    return 100 * min(radius - np.hypot(rel[0], rel[1]), half_height - abs(rel[2]))


def test_an_upright_goal_is_a_cylinder_and_no_candidate_is_inside_it(open_run):
    """The mug (a 4 cm radius, 10 cm tall cylinder) is located by its top face over the
    table: its half height travels with the target and its candidates, and neither the
    candidates nor the goal region made from them puts the tip inside the true mug."""
    from workers.planning.goal_region import region_goals

    run, truth = open_run
    reply, _ = find_goal("the blue cup", run.views, run.cloud, run.grid)
    t = reply.target
    assert t is not None and t.half_height is not None
    assert abs(t.half_height - 0.05) < 0.015, t.half_height
    for c in [*reply.candidates, *reply.touch]:
        assert c.target_half_height == t.half_height
        # on the perceived surface: within the localisation error (0.9 cm here) of the true one
        assert _inside_mug_cm(c.position, truth["blue mug"]) < 1.2
    extra, _ = region_goals(list(reply.candidates))
    assert extra
    deepest = max(_inside_mug_cm(g.position, truth["blue mug"]) for g in extra)
    # on the perceived cylinder, so no deeper in the true mug than its axis is off (1.0 cm
    # here); on the sphere of its horizontal radius they were 1.2 cm inside beyond that
    axis_off_cm = 100 * np.hypot(*(np.asarray(t.position)[:2] - truth["blue mug"][:2]))
    assert deepest < min(axis_off_cm + 0.1, 1.2), (deepest, axis_off_cm)
    above = [g for g in extra if g.approach[2] < -0.9]
    assert above and all(g.position[2] > truth["blue mug"][2] + 0.05 for g in above)
