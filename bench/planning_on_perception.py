"""Planning on perception's grids, the way the service does it: real perception in-process
(cached, `bench.perception_cache`), the detection's candidates planned exactly as
`server.orchestrator.planning.plan_reach` plans them (touch set, then stand-off, then replans
with a new seed and a larger budget), and the same on the ground-truth grid (an ablation: the
true goal centre and radius, the truth grid) for comparison. Per seed it prints whether the goal
was found, the candidates, the goal configurations IK finds and why the others fail
(`bench.goal_census`), the plan's outcome and times, and whether the plan is clear of the
scene's true obstacles (`truth_inside`: a plan through a board the perceived grid lacks is not).

    python -m bench.planning_on_perception --scenes clutter --seeds 0-9 [--refresh] [--census]

Candidates are regenerated from the cached grid and target with perception's own call
(`workers.perception.goal.find_goal`'s arguments), so a change to `hyreach.approach` shows up
without rerunning perception; `--cached-candidates` plans to the ones the run produced.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field

import numpy as np

from bench.goal_census import Census, all_directions, census, unknown_blame
from bench.perception_cache import CACHE_DIR, Perceived, perceived
from hyreach import DEFAULT_ARM
from hyreach.approach import approach_candidates
from hyreach.goals import GoalCandidate
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from sim_backend.ground_truth_grid import voxelise
from sim_backend.scenes import instantiate, load_scene
from workers.control.sweep import SweepSpec
from workers.perception.goal import NEAR_STANDOFF, TOUCH_STANDOFF
from workers.planning.planner import make_checker, plan_path
from workers.planning.problem import PlannerSettings, PlanningError

# the service's defaults (server.schemas.ReachOptions, workers.perception.messages.DetectRequest)
TAU, TIME_BUDGET, PLAN_ATTEMPTS = 6, 4.0, 3
DETECT_TOWARDS, DETECT_COUNT = (0.0, 0.0, 0.3), 4
RANGE_SLACK = 0.05  # as server.orchestrator.planning (read, not imported: no gateway deps)


def controller_range() -> tuple[Array, Array]:
    """(9,) lower and upper actuations of the controller's training sweep, with the slack."""
    lo, hi = SweepSpec().bounds()
    return lo - RANGE_SLACK, hi + RANGE_SLACK


def within_controller_range(q: Array) -> bool:
    lo, hi = controller_range()
    return bool(np.all((q >= lo) & (q <= hi)))


def detection_candidates(
    grid: OccupancyGrid, target: Array, radius: float
) -> tuple[list[GoalCandidate], list[GoalCandidate]]:
    """(stand-off, touch) candidates as perception's `find_goal` makes them."""
    toward = np.asarray(DETECT_TOWARDS)
    near = approach_candidates(grid, target, radius, toward, DETECT_COUNT, standoff=NEAR_STANDOFF)
    touch = approach_candidates(grid, target, radius, toward, DETECT_COUNT, standoff=TOUCH_STANDOFF)
    return near, touch


@dataclass
class Outcome:
    """How the orchestrator's loop ended: the plan's attempt, set, candidate, whether its goal
    configuration is in the controller's range; the failure reasons of the attempts before."""

    planned: bool = False
    attempt: int = -1
    set_name: str = ""
    goal_index: int = -1
    in_range: bool = False
    cost: float = float("nan")
    reasons: list[str] = field(default_factory=list)
    plan_s: float = 0.0
    tip_to_target_m: float = float("nan")
    waypoints: Array | None = None  # (W, 9) of the plan, when there is one
    truth_inside: int = -1  # see `truth_inside`


def orchestrate(
    grid: OccupancyGrid,
    start: Array,
    sets: list[tuple[str, list[GoalCandidate]]],
    tau: int = TAU,
    time_budget: float = TIME_BUDGET,
    attempts: int = PLAN_ATTEMPTS,
    prefer_range: bool = True,
) -> Outcome:
    """`plan_reach`'s loop in-process: the first plan in the controller's range, else the
    first plan at all. `prefer_range` also hands the planner that range as its preferred
    goal region (as the orchestrator does)."""
    region = None
    if prefer_range:
        lo, hi = controller_range()
        region = (tuple(lo.tolist()), tuple(hi.tolist()))
    out = Outcome()
    fallback: Outcome | None = None
    sets = [(n, c) for n, c in sets if c]
    t0 = time.perf_counter()
    for attempt in range(attempts):
        for name, cands in sets:
            extra = {} if region is None else {"goal_region": region}
            s = PlannerSettings(
                tau=tau, time_budget=min(120.0, time_budget * (1 + attempt)), seed=attempt, **extra
            )
            try:
                plan = plan_path(grid, DEFAULT_ARM, start, cands, s)
            except PlanningError as exc:
                out.reasons.append(exc.reason)
                if exc.reason == "start_infeasible":
                    out.plan_s = time.perf_counter() - t0
                    return out
                continue
            cand = cands[plan.goal_index]
            tip = plan.tip_poses[-1, :3, 3]
            got = Outcome(
                True,
                attempt,
                name,
                plan.goal_index,
                within_controller_range(plan.waypoints[-1]),
                plan.cost,
                list(out.reasons),
                0.0,
                float(np.linalg.norm(tip - np.asarray(cand.target or cand.position))),
                plan.waypoints,
            )
            if got.in_range:
                got.plan_s = time.perf_counter() - t0
                return got
            fallback = fallback or got
    if fallback is not None:
        fallback.plan_s = time.perf_counter() - t0
        return fallback
    out.plan_s = time.perf_counter() - t0
    return out


def truth_inside(p: Perceived, waypoints: Array) -> int:
    """The most soft backbone samples inside the scene's true obstacles at any of a plan's
    `waypoints` (W, 9), or rigid samples in collision with them (counted as 100 each): the
    ground-truth grid without the goal object itself (no carve, so nothing near the goal is
    freed). A plan through a board that the perceived grid lacks, or that a carve let through,
    scores above 0; one that only touches the goal scores 0."""
    inst = instantiate(load_scene(p.scene), p.seed)
    others = [g.shape for g in inst.goals if g.name != p.goal]
    grid = voxelise([*inst.obstacles, *others])
    checker = make_checker(grid, DEFAULT_ARM, PlannerSettings(tau=TAU))
    res = checker.check(np.asarray(waypoints, float))
    return int(np.max(res.soft_inside + 100 * res.rigid_hits))


@dataclass
class Row:
    scene: str
    seed: int
    which: str  # "perception" or "truth"
    found: bool
    error_cm: float | None
    n_near: int
    n_touch: int
    outcome: Outcome
    census: Census | None
    perceive_s: float


def rows_for(
    p: Perceived, with_census: bool, cached_candidates: bool, prefer_range: bool = True
) -> list[Row]:
    rows = []
    t = p.reply.target
    if t is not None:
        if cached_candidates:
            near, touch = list(p.reply.candidates), list(p.reply.touch)
        else:
            near, touch = detection_candidates(p.grid, np.asarray(t.position), t.radius)
        out = orchestrate(
            p.grid, p.home, [("touch", touch), ("standoff", near)], prefer_range=prefer_range
        )
        if out.waypoints is not None:
            out.truth_inside = truth_inside(p, out.waypoints)
        cen = census(p.grid, p.home, near + touch) if with_census else None
        err = None if p.error_m is None else p.error_m * 100
        rows.append(
            Row(p.scene, p.seed, "perception", True, err, len(near), len(touch), out, cen,
                p.timings.get("wall_s", 0.0))
        )  # fmt: skip
    else:
        rows.append(
            Row(p.scene, p.seed, "perception", False, None, 0, 0, Outcome(), None,
                p.timings.get("wall_s", 0.0))
        )  # fmt: skip
    grid = p.truth_grid()
    near, touch = detection_candidates(grid, p.true_centre, p.true_radius)
    out = orchestrate(
        grid, p.home, [("touch", touch), ("standoff", near)], prefer_range=prefer_range
    )
    if out.waypoints is not None:
        out.truth_inside = truth_inside(p, out.waypoints)
    cen = census(grid, p.home, near + touch) if with_census else None
    rows.append(Row(p.scene, p.seed, "truth", True, 0.0, len(near), len(touch), out, cen, 0.0))
    return rows


def format_row(r: Row) -> str:
    o = r.outcome
    err = "-" if r.error_cm is None else f"{r.error_cm:.1f}"
    if o.planned:
        res = (
            f"PLAN a{o.attempt} {o.set_name}[{o.goal_index}] "
            f"{'in' if o.in_range else 'OUT of'} range, cost {o.cost:.2f}, "
            f"tip-target {o.tip_to_target_m * 100:.1f} cm, "
            + (f"through true obstacles ({o.truth_inside})" if o.truth_inside else "truly clear")
        )
    elif not r.found:
        res = "goal not found"
    else:
        res = f"FAIL ({', '.join(sorted(set(o.reasons)))})"
    line = (
        f"{r.scene:8s} {r.seed:2d} {r.which:10s} err {err:>4s} cm  cands {r.n_near}+{r.n_touch}"
        f"  {res}  plan {o.plan_s:.1f} s"
    )
    if r.census is not None:
        line += "\n" + r.census.describe(indent="      ")
    return line


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", default="clutter", help="comma-separated scene names")
    ap.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5")
    ap.add_argument("--goal", default="red apple")
    ap.add_argument("--refresh", action="store_true", help="rerun perception, ignore the cache")
    ap.add_argument("--census", action="store_true", help="why goal configurations fail")
    ap.add_argument(
        "--blame",
        action="store_true",
        help="where unknown voxels block the rigid links, over approaches from all directions",
    )
    ap.add_argument("--cached-candidates", action="store_true")
    ap.add_argument(
        "--no-controller-range",
        action="store_true",
        help="do not pass the controller's training range as the planner's goal_region",
    )
    args = ap.parse_args()
    print(f"perception cache: {CACHE_DIR}/")
    summary: dict[tuple[str, str], list[tuple[bool, bool]]] = {}
    for scene in args.scenes.split(","):
        for seed in parse_seeds(args.seeds):
            p = perceived(scene, seed, args.goal, args.refresh)
            for r in rows_for(p, args.census, args.cached_candidates, not args.no_controller_range):
                print(format_row(r), flush=True)
                o = r.outcome
                summary.setdefault((scene, r.which), []).append((o.planned, o.in_range))
            if args.blame and p.reply.target is not None:
                t = p.reply.target
                cands = all_directions(np.asarray(t.position), t.radius)
                blame = unknown_blame(p.grid, p.home, cands)
                print(f"      perception grid: {blame.describe()}", flush=True)
    for (scene, which), ok in summary.items():
        n_in = sum(i for _, i in ok)
        print(
            f"{scene} {which}: {sum(p for p, _ in ok)}/{len(ok)} planned, {n_in} with the goal "
            "configuration in the controller's range"
        )


if __name__ == "__main__":
    main()
