"""The correction after a refused final check (`server.orchestrator.correcting`): the goal is
moved to where the tip camera located it, or planned to again from where the arm is when the
tip ended off the plan's end; nothing else triggers a second approach."""

from __future__ import annotations

import numpy as np

from hyreach.occupancy import FREE, OccupancyGrid
from server.orchestrator.correcting import MAX_RELOCATE_M, RELOCATE_M, correction
from server.orchestrator.verify import Verdict
from workers.perception.messages import DetectionReply, Target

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
