"""The correction after a refused final check (`server.orchestrator.correcting`): the goal is
moved to where the tip camera located it, or planned to again from where the arm is when the
tip ended off the plan's end; nothing else triggers a second approach."""

from __future__ import annotations

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from hyreach.goals import GoalCandidate
from hyreach.occupancy import FREE, OCCUPIED, OccupancyGrid
from server.orchestrator.correcting import (
    DEFLECTED_M,
    MAX_BACK,
    MAX_RELOCATE_M,
    RELOCATE_M,
    correction,
    correction_start,
    deflection_backs,
)
from server.orchestrator.verify import Verdict
from workers.perception.messages import DetectionReply, Target
from workers.planning.planner import make_checker
from workers.planning.problem import PlannerSettings

GRID = OccupancyGrid.empty(np.array([-0.45, -0.65, -0.04]), np.array([1.2, 0.65, 1.0]), 0.01, FREE)
PERCEIVED = np.array([0.80, 0.0, 0.20])
TIP = np.array([0.72, 0.0, 0.22])


def _detection() -> DetectionReply:
    target = Target(
        label="apple",
        position=tuple(PERCEIVED),
        radius=0.03,
        confidence=0.9,
        n_views=4,
        n_points=100,
        confirmed=True,
        surface=((0.77, 0.0, 0.20),),
    )
    return DetectionReply(found=True, query="the red apple", label="apple", target=target)


def _refused(centre, located="backed_off") -> Verdict:
    evidence = {"located_from": located, "centre_m": None if centre is None else centre}
    return Verdict(False, "goal seen 3.0 cm from the tip", evidence)


def test_a_goal_located_elsewhere_close_up_is_moved_there_and_faced_from_the_tip():
    seen = PERCEIVED + np.array([0.0, 0.03, -0.01])
    fix = correction(_refused(seen), _detection(), TIP, 0.004, GRID, "the red apple")
    assert fix is not None and abs(fix.moved_m - np.linalg.norm(seen - PERCEIVED)) < 1e-9
    t = fix.detection.target
    assert t is not None
    np.testing.assert_allclose(t.position, seen)
    np.testing.assert_allclose(t.surface[0], np.array([0.77, 0.03, 0.19]))
    assert fix.detection.candidates and fix.detection.touch
    first = fix.detection.candidates[0]
    a = np.asarray(first.approach)  # the first candidate approaches from the tip's side
    to_tip = (TIP - seen) / np.linalg.norm(TIP - seen)
    assert -a @ to_tip > 0.8
    p = np.asarray(first.position)
    assert abs(np.linalg.norm(p - seen) - (0.03 + 0.01)) < 2e-3  # the stand-off off its sphere


def test_a_small_or_implausible_move_or_a_shape_not_ranged_by_size_changes_nothing():
    det = _detection()
    near = PERCEIVED + np.array([0.5 * RELOCATE_M, 0.0, 0.0])
    far = PERCEIVED + np.array([0.0, 1.5 * MAX_RELOCATE_M, 0.0])
    assert correction(_refused(near), det, TIP, 0.004, GRID, "the red apple") is None
    assert correction(_refused(far), det, TIP, 0.004, GRID, "the red apple") is None
    moved = PERCEIVED + np.array([0.0, 0.03, 0.0])
    assert correction(_refused(moved), det, TIP, 0.004, GRID, "the green cube") is None
    assert correction(_refused(moved, "none"), det, TIP, 0.004, GRID, "the red apple") is None
    assert correction(Verdict(True, "", {}), det, TIP, 0.05, GRID, "the red apple") is None


def test_a_tip_that_ended_off_the_plan_replans_to_the_same_goal():
    det = _detection().model_copy(update={"candidates": _detection_candidates()})
    fix = correction(_refused(None, "none"), det, TIP, 0.035, GRID, "the green cube")
    assert fix is not None and fix.detection is det and "3.5 cm" in fix.why
    assert correction(_refused(None, "none"), _detection(), TIP, 0.035, GRID, "x") is None


def _detection_candidates():
    from hyreach.approach import approach_candidates

    return approach_candidates(GRID, PERCEIVED, 0.03, TIP, 2, standoff=0.01)


def test_a_correction_from_a_pose_in_contact_first_backs_along_the_followed_plan():
    """The end pose's soft segment pressed into something (infeasible at tau 0): the arm backs
    through the followed plan's configurations, last first, to the first feasible one; from a
    feasible end pose it does not move; with everything behind it blocked it is refused."""
    home = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
    plan = np.array(
        [home + np.r_[0.0, 0.08 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for k in range(5)]
    )
    tips = tip_pose(plan, DEFAULT_ARM)[:, :3, 3]
    assert np.linalg.norm(tips[-1] - tips[-3]) > 0.06  # the plan moves the tip
    grid = OccupancyGrid(GRID.states.copy(), GRID.origin, GRID.voxel)
    centres = grid.centers(np.indices(grid.shape).reshape(3, -1).T)
    near_end = np.linalg.norm(centres - tips[-1], axis=1) < 0.04
    grid.states.reshape(-1)[near_end] = OCCUPIED
    checker = make_checker(grid, DEFAULT_ARM, PlannerSettings(method="ours", tau=0))
    feasible = checker.feasible(plan)
    assert not feasible[-1] and feasible[0]
    route = correction_start(checker, plan[-1], plan)
    assert route is not None and len(route) >= 2
    np.testing.assert_allclose(route, plan[::-1][: len(route)])
    assert checker.feasible(route[-1][None])[0] and not checker.feasible(np.array(route[:-1])).any()
    assert correction_start(checker, plan[0], plan) == []
    # a deflection backs through at least as many, feasible end pose or not
    np.testing.assert_allclose(correction_start(checker, plan[0], plan, at_least=5), plan[::-1])
    assert correction_start(checker, plan[-1], plan[-1:]) is None


def test_a_deflected_tip_backs_to_the_last_waypoint_it_passed_on_track():
    """Waypoints passed within DEFLECTED_M, then farther off (leaves bent the segment): back
    through the plan's configurations to the last one on track; at least the plan's end."""
    on, off = DEFLECTED_M - 0.005, DEFLECTED_M + 0.02
    assert deflection_backs([on] * 20 + [off] * 3) == 4  # the end, then back to waypoint 19
    assert deflection_backs([on] * 10) == 1  # deflected after the path (the approach)
    assert deflection_backs([off] * 10) == MAX_BACK  # never on track: as far as allowed
    assert deflection_backs([on, None, off, off]) == 4  # an unreported waypoint is not on track


def test_a_deflected_correction_comes_from_another_side():
    """The tip ended off the plan's end: the candidates whose approach lies within the used
    one's angle tolerance are dropped (the same side met the same leaves); all are kept when
    every candidate is on that side."""
    det = _detection()
    side = GoalCandidate(position=(0.77, 0.0, 0.2), approach=(1.0, 0.0, 0.0))
    near_side = GoalCandidate(position=(0.77, 0.01, 0.2), approach=(0.95, 0.312, 0.0))
    other = GoalCandidate(position=(0.8, -0.03, 0.2), approach=(0.0, 1.0, 0.0))
    det = det.model_copy(update={"candidates": [side, near_side, other], "touch": [side]})
    refused = Verdict(False, "goal not seen in the final tip views", {"located_from": "none"})
    fix = correction(refused, det, TIP, 0.05, GRID, "the red apple", used=side)
    assert fix is not None and fix.deflected and "another side" in fix.why
    assert fix.detection.candidates == [other] and fix.detection.touch == []
    lone = det.model_copy(update={"candidates": [side, near_side], "touch": []})
    fix = correction(refused, lone, TIP, 0.05, GRID, "the red apple", used=side)
    assert fix is not None and fix.detection.candidates == [side, near_side]
