"""Goal configurations: feasible arm configurations (9,) whose model tip reaches a goal
candidate within its tolerances, found by IK from many seeds.

The task (tip position + tangent, 5 constraints) leaves the nine actuations four degrees of
redundancy; damped least squares converges to whichever posture is nearest its seed, and in
foliage most postures put a rigid link in the leaves. So the search spreads over the
redundancy: seeds drawn uniformly over the planning bounds and around the start, and IK aimed at
tangents tilted inside the candidate's angle tolerance (a 0.6 rad cone moves the soft segment's
base by ~10 cm: different wrist placements), and posture seeds that place the soft segment's
base, the mount and the wrist in free space and bend the segment from there to the goal
(`workers.planning.postures`: in front of a board's hole, outside a plant's leaves). When the
candidates' own directions have no feasible posture, the goal is taken as a region: the same
stand-off from any other direction (`workers.planning.goal_region`). Every solution kept is
re-measured against its goal (position and angle error) and passes the planner's checker.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hyreach.arm_description import N_JOINTS, ArmDescription
from hyreach.backbone import tip_pose
from hyreach.ik import solve_ik
from hyreach.se3 import Array
from workers.planning.blockers import nearest_to_clear
from workers.planning.checker import FeasibilityChecker
from workers.planning.goal_region import region_goals
from workers.planning.postures import posture_seeds
from workers.planning.problem import GoalCandidate, PlannerSettings, PlanningError

MAX_GOAL_CONFIGS = 6  # per candidate
IK_ROUNDS = 8  # at most; a round that finds any solution ends the search
GOAL_CANDIDATES_USED = 3
TILT_SHARE = 0.8  # tilts up to this share of the candidate's angle tolerance
SEEDS_PER_TILT = 4
IK_TIME_SHARE = 0.3  # of the time budget: later rounds stop once IK has used this much
MAX_REJECTED_KEPT = 256  # refused IK solutions kept to say where unknown space blocks them


def tilted(a: Array, angle: Array, azimuth: Array) -> Array:
    """Unit directions (N, 3) at `angle` (N,) rad from the unit vector `a` (3,), turned by
    `azimuth` (N,) rad about it."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    side = np.cos(azimuth)[:, None] * e1 + np.sin(azimuth)[:, None] * e2
    return np.cos(angle)[:, None] * a + np.sin(angle)[:, None] * side


def candidate_errors(arm: ArmDescription, u: Array, cand: GoalCandidate) -> tuple[Array, Array]:
    """Model tip position error (B,) m and tangent angle error (B,) rad of u (B, 9) against
    the candidate."""
    T = tip_pose(u, arm)
    pe = np.linalg.norm(T[:, :3, 3] - np.asarray(cand.position), axis=1)
    cos = np.clip(T[:, :3, 2] @ np.asarray(cand.approach), -1.0, 1.0)
    return pe, np.arccos(cos)


def _seeds(
    rnd: int,
    n: int,
    start: Array,
    lower: Array,
    upper: Array,
    region: tuple[Array, Array] | None,
    rng: np.random.Generator,
) -> Array:
    """Seeds (n, 9): uniform over the bounds; round 0 starts with the start and three small
    perturbations of it, later rounds perturb a third of them widely around the start; with a
    preferred `region` (lower, upper (9,), within the bounds), a third drawn inside it."""
    seeds = lower + rng.random((n, 9)) * (upper - lower)
    k = n // 3
    if rnd == 0:
        seeds[0] = start
        seeds[1:4, :N_JOINTS] = start[:N_JOINTS] + rng.normal(0, 0.2, (min(3, n - 1), N_JOINTS))
    else:
        seeds[:k, :N_JOINTS] = start[:N_JOINTS] + rng.normal(0, 0.6, (k, N_JOINTS))
    if region is not None and k:
        lo, hi = region
        seeds[n - k :] = lo + rng.random((k, 9)) * (hi - lo)
    return np.clip(seeds, lower, upper)


def preferred_region(
    settings: PlannerSettings, lower: Array, upper: Array
) -> tuple[Array, Array] | None:
    """The settings' goal region clipped to the bounds (lower, upper (9,)), None when unset or
    when it does not overlap them."""
    if settings.goal_region is None:
        return None
    lo = np.maximum(np.asarray(settings.goal_region[0], float), lower)
    hi = np.minimum(np.asarray(settings.goal_region[1], float), upper)
    return (lo, hi) if np.all(lo <= hi) else None


def in_region(u: Array, region: tuple[Array, Array] | None) -> NDArray[np.bool_]:
    """Whether each configuration (B, 9) lies in `region` (all true without one)."""
    if region is None:
        return np.ones(len(u), dtype=bool)
    return np.all((u >= region[0]) & (u <= region[1]), axis=1)


def _solve(
    arm: ArmDescription,
    cand: GoalCandidate,
    seeds: Array,
    lower: Array,
    upper: Array,
    tilt: bool,
    rng: np.random.Generator,
) -> Array:
    """IK solutions (S, 9) from `seeds`, within the candidate's tolerances: aimed at its own
    tangent, or (tilt) each group of seeds at a tangent drawn inside its angle tolerance."""
    p, a = np.asarray(cand.position), np.asarray(cand.approach)
    if not tilt:
        u, pe, ae = solve_ik(arm, p, a, seeds, lower, upper)
        return u[(pe <= cand.position_tolerance) & (ae <= cand.angle_tolerance)]
    groups = np.array_split(seeds, max(1, len(seeds) // SEEDS_PER_TILT))
    angle = TILT_SHARE * cand.angle_tolerance * np.sqrt(rng.random(len(groups)))
    dirs = tilted(a, angle, rng.uniform(0.0, 2 * np.pi, len(groups)))
    u = np.concatenate(
        [solve_ik(arm, p, d, g, lower, upper)[0] for g, d in zip(groups, dirs, strict=True)]
    )
    pe, ae = candidate_errors(arm, u, cand)
    return u[(pe <= cand.position_tolerance) & (ae <= cand.angle_tolerance)]


def _search(
    checker: FeasibilityChecker,
    arm: ArmDescription,
    cand: GoalCandidate,
    seeds: Array,
    start: Array,
    lower: Array,
    upper: Array,
    tally: _Tally,
    rng: np.random.Generator,
) -> Array:
    """Feasible IK solutions (F, 9) for one goal: half the random `seeds` aimed at its own
    tangent, half (when there are >= 8) at tangents tilted inside its angle tolerance, and
    posture seeds (`postures.posture_seeds`, half near the `start`) aimed at its own tangent;
    `tally` counts what IK
    gave and what the checker refused."""
    n = len(seeds)
    half = n // 2 if n >= 8 else n
    u = _solve(arm, cand, seeds[:half], lower, upper, False, rng)
    if half < n:
        u = np.concatenate([u, _solve(arm, cand, seeds[half:], lower, upper, True, rng)])
    posture = posture_seeds(
        arm,
        np.asarray(cand.position),
        np.asarray(cand.approach),
        n,
        lower,
        upper,
        checker,
        rng,
        start,
    )
    if len(posture):
        u = np.concatenate([u, _solve(arm, cand, posture, lower, upper, False, rng)])
    tally.converged += len(u)
    if not len(u):
        return u
    ok = checker.feasible(u)
    if sum(map(len, tally.rejected)) < MAX_REJECTED_KEPT:
        tally.rejected.append(u[~ok])
    return u[ok]


@dataclass
class _Tally:
    """What the goal search saw: IK solutions within tolerance, and some the checker refused."""

    converged: int = 0
    rejected: list[Array] = field(default_factory=list)


def goal_configurations(
    checker: FeasibilityChecker,
    arm: ArmDescription,
    start: Array,
    candidates: list[GoalCandidate],
    lower: Array,
    upper: Array,
    settings: PlannerSettings,
    rng: np.random.Generator,
) -> tuple[Array, Array]:
    """Feasible IK solutions (G, 9) for the candidates and the candidate index of each (G,),
    per candidate those inside the preferred region (`goal_region`) first, then those whose
    soft segment touches least (a touch deflects the real segment's tip), then nearest the
    start. Rounds of `ik_seeds` random seeds and as many posture seeds go over the candidates
    still to search, best candidate first (`_search`); later rounds spread the random seeds
    wider. A candidate is done once it has solutions (inside the region, when one is
    preferred). The rounds stop after one that found any (with a region: any inside it, or any
    at all from round 2 on), once `GOAL_CANDIDATES_USED` candidates are done, after
    `IK_ROUNDS` rounds, or (from round 2 on) once IK has used `IK_TIME_SHARE` of the time
    budget. When they found nothing inside the region, the goal becomes a region: the same
    stand-off from every other direction (`goal_region.region_goals`), searched once each until
    `GOAL_CANDIDATES_USED` of them have solutions (owned by the candidate they came from). With
    no solution at all, the `PlanningError` says which of "IK found nothing", "blocked by
    unknown space" (some solutions are refused only for unknown voxels; `look_at` is where
    they block the one nearest to feasible, from `blockers.nearest_to_clear`) and
    "unreachable in the grid" it was."""
    found: dict[int, Array] = {}
    tally = _Tally()
    t0 = time.perf_counter()
    n = settings.ik_seeds
    region = preferred_region(settings, lower, upper)

    def done(ci: int) -> bool:
        return ci in found and bool(in_region(found[ci], region).any())

    def keep(ci: int, u: Array) -> None:
        if ci in found:
            u = np.concatenate([found[ci], u])
        if len(u):
            far = np.linalg.norm(u - start, axis=1)
            touching = checker.counts(u)[1]  # soft samples in contact: each may deflect the tip
            found[ci] = u[np.lexsort((far, touching, ~in_region(u, region)))][:MAX_GOAL_CONFIGS]

    for rnd in range(IK_ROUNDS):
        if rnd >= 2 and time.perf_counter() - t0 > IK_TIME_SHARE * settings.time_budget:
            break
        for ci, cand in enumerate(candidates):
            if done(ci) or sum(map(done, found)) >= GOAL_CANDIDATES_USED:
                continue
            seeds = _seeds(rnd, n, start, lower, upper, region, rng)
            keep(ci, _search(checker, arm, cand, seeds, start, lower, upper, tally, rng))
        if found and (region is None or rnd >= 2 or any(map(done, found))):
            break
    if not any(map(done, found)):
        extra, parent = region_goals(candidates)
        by_goal: dict[int, Array] = {}
        for gi, goal in enumerate(extra):
            if sum(bool(in_region(u, region).any()) for u in by_goal.values()) >= (
                GOAL_CANDIDATES_USED
            ):
                break
            seeds = _seeds(1, n, start, lower, upper, region, rng)
            u = _search(checker, arm, goal, seeds, start, lower, upper, tally, rng)
            if len(u):
                by_goal[gi] = u
                keep(parent[gi], u)
    sols = [found[ci] for ci in sorted(found)]
    owner = [ci for ci in sorted(found) for _ in range(len(found[ci]))]
    if not sols or not owner:
        raise _no_goal_error(checker, tally)
    return np.concatenate(sols), np.asarray(owner)


def _no_goal_error(checker: FeasibilityChecker, tally: _Tally) -> PlanningError:
    """The `PlanningError` for a goal search that found no feasible configuration, naming its
    cause (see `goal_configurations`)."""
    refused = np.concatenate(tally.rejected) if tally.rejected else np.empty((0, 9))
    spot = nearest_to_clear(checker, refused) if len(refused) else None
    if tally.converged == 0:
        cause = (
            "IK found nothing: no arm configuration reaches the goal within its tolerances "
            "(out of reach or outside the joint bounds)"
        )
    elif spot is not None:
        cause = (
            f"blocked by unknown space: of {tally.converged} IK solutions, some are refused "
            "only for unobserved voxels; those in the way of the nearest to feasible lie around "
            f"({spot[0]:.2f}, {spot[1]:.2f}, {spot[2]:.2f}) m"
        )
    else:
        cause = (
            f"unreachable in the grid: all {tally.converged} IK solutions put a rigid link in "
            "occupied space, the arm into itself or the soft segment into more contact than "
            "tau allows"
        )
    return PlanningError(
        "no_goal_configuration",
        f"no feasible arm configuration reaches any goal candidate ({cause})",
        look_at=None if spot is None else (float(spot[0]), float(spot[1]), float(spot[2])),
    )
