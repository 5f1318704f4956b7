"""The goal as a region: besides perception's few approach candidates (directions whose ray to
the object is clear), any direction the tip can come from at the same stand-off, so the goal
search can use every approach the grid leaves reachable (the soft segment may brush what lies
on the way, within tau) when the candidates' own directions have no feasible posture.
"""

from __future__ import annotations

import numpy as np

from hyreach.approach import sphere_directions
from hyreach.goals import GoalCandidate
from hyreach.se3 import Array

REGION_DIRECTIONS = 64  # drawn over the sphere; those from below the object are dropped
MIN_SEPARATION = 0.9  # cos: region directions differ from the candidates' by > ~25 degrees
LOWEST = -0.2  # outward z: directions from further below the object's centre are skipped


def region_goals(
    candidates: list[GoalCandidate], towards: Array | None = None
) -> tuple[list[GoalCandidate], list[int]]:
    """Extra goals around each distinct goal object the candidates name (those with a
    `target`): the tip at the same stand-off from the surface as the candidate, approaching
    along the inward direction, for directions spread over the sphere (not from below) and
    distinct from the candidates' own, ordered by how directly they face `towards` (3,) m (the
    arm's shoulder by default). Returns the goals and, for each, the index of the candidate it
    was made from (its tolerances carry over)."""
    out: list[GoalCandidate] = []
    parent: list[int] = []
    seen: set[tuple[float, ...]] = set()
    dirs = sphere_directions(REGION_DIRECTIONS)
    dirs = dirs[dirs[:, 2] > LOWEST]
    for i, c in enumerate(candidates):
        if c.target is None:
            continue
        key = tuple(round(x, 4) for x in c.target)
        if key in seen:
            continue
        seen.add(key)
        centre = np.asarray(c.target, float)
        gap = float(np.linalg.norm(np.asarray(c.position) - centre))  # radius + stand-off
        own = np.array([k.approach for k in candidates if k.target == c.target])
        to = (np.array([0.0, 0.0, 0.16]) if towards is None else np.asarray(towards)) - centre
        to /= np.linalg.norm(to) or 1.0
        for d in dirs[np.argsort(-(dirs @ to), kind="stable")]:
            if len(own) and np.max(own @ -d) > MIN_SEPARATION:
                continue
            out.append(
                c.model_copy(update={"position": tuple(centre + gap * d), "approach": tuple(-d)})
            )
            parent.append(i)
    return out, parent


__all__ = ["region_goals"]
