"""CORRECTING: one more approach after a final check that refused DONE, from what the robot
learned at the end of the reach.

Two things a refusal can show (`server.orchestrator.verify`), each from sensed data only:

- the goal's centre, as the tip camera located it from the end pose (a round goal's silhouette
  from view B or F), lies more than `RELOCATE_M` from where perception's multi-view location
  put it: close up, the goal fills the view, while from the exploration views it was a few
  pixels, partly hidden by what lies in front of it (a hole's rim, leaves). The goal is moved
  there and approached again from the arm's configuration now, its candidates drawn in the
  grid facing the tip (`hyreach.approach.approach_candidates`);
- the sensed tip ended more than `SUCCESS_TOLERANCE_M` from the plan's end (a touch, or leaves
  the grid did not hold, deflected the soft segment): the arm backs along the plan it followed
  to the last waypoint it passed within `DEFLECTED_M` (`deflection_backs`), and the same goal is
  planned to again from there, from the other sides first (its candidates whose approach is
  more than their angle tolerance from the deflected one's; all of them when there are none).

When the end pose is not feasible in the grid for the new goal (the soft segment pressed into
leaves the old goal's carve had freed), the arm first backs along the plan it followed, last
configuration first, to the first one that is (`correction_start`), and plans from there.
The new plan is executed with the same guard and guarded approach, and the final check runs
again; the reach ends with that verdict. Nothing here reads the simulator's truth."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hyreach.approach import approach_candidates
from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from server.orchestrator.verify import SUCCESS_TOLERANCE_M, Verdict, round_goal
from workers.perception.goal import NEAR_STANDOFF, TOUCH_STANDOFF
from workers.perception.messages import DetectionReply
from workers.planning.checker import FeasibilityChecker

RELOCATE_M = 0.01  # m: a sighted centre this far from the perceived one moves the goal
MAX_RELOCATE_M = 0.08  # m: farther than this the sighting is of something else; not used
CANDIDATES = 4  # per stand-off set, as perception's detect replies
MAX_BACK = 6  # the followed plan's configurations the arm may back through before replanning
# m: the followed path's waypoints are passed within about 2 cm (feedforward, development
# reaches); a deflection shows as the tip farther than this from them
DEFLECTED_M = 0.025


@dataclass(frozen=True)
class Correction:
    """The detection to plan to again and why (`why`: for the `correcting` event)."""

    detection: DetectionReply
    why: str
    moved_m: float = 0.0  # how far the goal's centre moved (m)
    deflected: bool = False  # the tip ended off the plan's end: back along the plan first


def correction(
    verdict: Verdict,
    detection: DetectionReply,
    p_tip: Array,
    tip_error_m: float,
    grid: OccupancyGrid,
    goal_text: str,
    used: GoalCandidate | None = None,
) -> Correction | None:
    """What to approach again after the refused `verdict` for the perceived `detection`,
    with the sensed end tip at `p_tip` (3,) m, `tip_error_m` from the plan's end (the plan
    went to candidate `used`); None when nothing sensed says where to go better (or the
    refusal was not about where the tip is)."""
    target = detection.target
    if verdict.reached or target is None:
        return None
    centre = verdict.evidence.get("centre_m")
    located = verdict.evidence.get("located_from") in ("backed_off", "final")
    p_tip = np.asarray(p_tip, float)
    if centre is not None and located and round_goal(goal_text):
        c = np.asarray(centre, float)
        moved = float(np.linalg.norm(c - np.asarray(target.position, float)))
        if RELOCATE_M < moved <= MAX_RELOCATE_M:
            # the goal's own reconstructed points move with it (a round goal: its sphere)
            shift = c - np.asarray(target.position, float)
            surface = (
                tuple(
                    (float(x), float(y), float(z)) for x, y, z in np.asarray(target.surface) + shift
                )
                if target.surface
                else ()
            )
            moved_target = target.model_copy(
                update={"position": (float(c[0]), float(c[1]), float(c[2])), "surface": surface}
            )
            hh = target.half_height
            near = approach_candidates(
                grid, c, target.radius, p_tip, CANDIDATES, standoff=NEAR_STANDOFF, half_height=hh
            )
            touch = approach_candidates(
                grid, c, target.radius, p_tip, CANDIDATES, standoff=TOUCH_STANDOFF, half_height=hh
            )
            if near or touch:
                again = detection.model_copy(
                    update={"target": moved_target, "candidates": near, "touch": touch}
                )
                why = (
                    f"the tip camera located the goal {100 * moved:.1f} cm from where the "
                    "exploration views put it"
                )
                return Correction(again, why, moved)
    if tip_error_m > SUCCESS_TOLERANCE_M and (detection.candidates or detection.touch):
        why = f"the tip ended {100 * tip_error_m:.1f} cm from the plan's end"
        again = detection
        if used is not None:
            near = [c for c in detection.candidates if _apart(c, used)]
            touch = [c for c in detection.touch if _apart(c, used)]
            if near or touch:
                again = detection.model_copy(update={"candidates": near, "touch": touch})
                why += "; from another side"
        return Correction(again, why, deflected=True)
    return None


def _apart(c: GoalCandidate, used: GoalCandidate) -> bool:
    """Whether candidate `c`'s approach is more than its angle tolerance from `used`'s."""
    cos = float(np.dot(c.approach, used.approach))
    return bool(np.arccos(np.clip(cos, -1.0, 1.0)) > c.angle_tolerance)


def deflection_backs(errors: Sequence[float | None], most: int = MAX_BACK) -> int:
    """How many of the followed plan's configurations, last first, to back through after a
    deflection: to the last path waypoint the sensed tip passed within `DEFLECTED_M`
    (`errors` (P,): its distance to each path waypoint, m, None where not reported; path
    waypoint i is the plan's configuration i + 1, the plan's last is P); at least 1 (the
    plan's end), at most `most`."""
    P = len(errors)
    on_track = [i for i, e in enumerate(errors) if e is not None and e <= DEFLECTED_M]
    last = on_track[-1] if on_track else -1
    return int(min(max(1, P - last), most))


def correction_start(
    checker: FeasibilityChecker,
    here: Array,
    waypoints: Array,
    at_least: int = 0,
    most: int = MAX_BACK,
) -> list[Array] | None:
    """The configurations (each (9,)) to back through before planning the correction from
    `here` (9,): [] when `at_least` is 0 and `here` is feasible for `checker`; else the
    followed plan's `waypoints` (W, 9), last first, at least `at_least` of them (a
    deflection's, `deflection_backs`) and on to the first feasible one (the arm came that
    way, the planner certified the edges between them), at most `most` of them; None when
    none of those is feasible."""
    if at_least == 0 and checker.feasible(np.asarray(here, float)[None])[0]:
        return []
    route: list[Array] = []
    for u in np.asarray(waypoints, float)[::-1][: max(most, at_least)]:
        route.append(u)
        if len(route) >= at_least and checker.feasible(u[None])[0]:
            return route
    return None


__all__ = [
    "DEFLECTED_M",
    "MAX_BACK",
    "MAX_RELOCATE_M",
    "RELOCATE_M",
    "Correction",
    "correction",
    "correction_start",
    "deflection_backs",
]
