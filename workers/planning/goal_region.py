"""The goal as a region: besides perception's few approach candidates (directions whose ray to
the object is clear), any direction the tip can come from at the same stand-off, so the goal
search can use every approach the grid leaves reachable (the soft segment may brush what lies
on the way, within tau) when the candidates' own directions have no feasible posture.
"""

from __future__ import annotations

import numpy as np

from hyreach.approach import sphere_directions
from hyreach.goals import GoalCandidate, object_extent
from hyreach.se3 import Array

REGION_DIRECTIONS = 64  # drawn over the sphere; those from below the object are dropped
# cos: region directions differ from the candidates' by > ~8 degrees. A candidate's own search
# tilts its tangent at its own tip position; it never moves the tip round the object, so a
# direction 10-25 degrees off is a different goal (clutter seed 1002 plans only from one).
MIN_SEPARATION = 0.99
LOWEST = -0.2  # outward z: directions from further below the object's centre are skipped
DEEPEST = -0.005  # m: no region goal lies deeper than this inside the object's model surface


def region_goals(
    candidates: list[GoalCandidate], towards: Array | None = None
) -> tuple[list[GoalCandidate], list[int]]:
    """Extra goals around each distinct goal object the candidates name (those with a
    `target`): the tip at the same stand-off from the surface as the candidate (the surface of
    its sphere, or of its upright cylinder when it has a `target_half_height`:
    `hyreach.goals.object_extent`, so no goal lies inside a mug's top), approaching along the
    inward direction, for directions spread over the sphere (not from below) and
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
        gap = float(np.linalg.norm(np.asarray(c.position) - centre))  # extent + stand-off
        own_extent = object_extent(-np.asarray(c.approach), c.target_radius, c.target_half_height)
        # a box's face, met by its surface points, lies inside the cylinder round its corners
        standoff = max(gap - float(own_extent[0]), DEEPEST)
        own = np.array([k.approach for k in candidates if k.target == c.target])
        to = (np.array([0.0, 0.0, 0.16]) if towards is None else np.asarray(towards)) - centre
        to /= np.linalg.norm(to) or 1.0
        order = dirs[np.argsort(-(dirs @ to), kind="stable")]
        reach = object_extent(order, c.target_radius, c.target_half_height) + standoff
        for d, r in zip(order, reach, strict=True):
            if len(own) and np.max(own @ -d) > MIN_SEPARATION:
                continue
            update = {"position": tuple(centre + float(r) * d), "approach": tuple(-d)}
            out.append(c.model_copy(update=update))
            parent.append(i)
    return out, parent


__all__ = ["region_goals"]
