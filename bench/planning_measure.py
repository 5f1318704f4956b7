"""Measurements behind the planning benchmark: collision-checking throughput, and one planning
problem solved by our planner (`plan_path`) and by OMPL's RRTstar and RRTConnect on the very
same checker, goal configurations, bounds, metric and budget."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from bench.planning_ompl import OmplPlanner, path_passes, plan_ompl
from bench.planning_problems import Problem, home, prepare, random_configurations
from hyreach.arm_description import ArmDescription
from hyreach.occupancy import OccupancyGrid
from workers.planning.checker import CheckMode, FeasibilityChecker
from workers.planning.edges import even_samples, path_cost
from workers.planning.planner import plan_path
from workers.planning.problem import PlanningError
from workers.planning.shortcut import shortcut

OMPL_PLANNERS: tuple[OmplPlanner, ...] = ("RRTstar", "RRTConnect")


@dataclass(frozen=True)
class Throughput:
    """Configurations checked per second, by wall clock and by this thread's CPU time."""

    mode: str
    batch: int
    wall_rate: float
    cpu_rate: float
    feasible_fraction: float


def throughput(
    grid: OccupancyGrid,
    arm: ArmDescription,
    mode: CheckMode,
    batch: int,
    n_configs: int,
    repeats: int = 5,
    seed: int = 0,
) -> Throughput:
    """Check `n_configs` random configurations around HOME in calls of `batch` configurations
    (`batch` = 1: one `feasible` call per configuration); median rates over `repeats` runs."""
    checker = FeasibilityChecker(grid, arm, mode=mode)
    u = random_configurations(n_configs, seed)
    checker.feasible(u[:2])  # compiled already (numba cache); warm the caches
    walls, cpus, ok = [], [], 0.0
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        if batch == 1:
            hits = sum(bool(checker.feasible(u[i])[0]) for i in range(n_configs))
        else:
            hits = sum(
                int(checker.feasible(u[i : i + batch]).sum()) for i in range(0, n_configs, batch)
            )
        cpus.append(time.thread_time() - c0)
        walls.append(time.perf_counter() - w0)
        ok = hits / n_configs
    return Throughput(
        mode, batch, n_configs / float(np.median(walls)), n_configs / float(np.median(cpus)), ok
    )


@dataclass(frozen=True)
class EdgeCost:
    """Edges certified by the clearance against the same edges evenly spaced at the margin's
    step: share feasible (both agree or the counts say how often not), configurations checked
    per edge (median, feasible and infeasible edges apart) and CPU seconds per edge."""

    n_edges: int
    feasible: float
    disagree: int
    certified_feasible: float
    certified_infeasible: float
    even_feasible: float
    even_infeasible: float
    certified_s: float
    even_s: float


def edge_cost(
    grid: OccupancyGrid, arm: ArmDescription, n_edges: int, seed: int = 0, spread: float = 0.25
) -> EdgeCost:
    """Random edges around HOME (each end from `random_configurations`, the other end a normal
    step of `spread` rad per joint and 30 kPa per chamber): checked by the planner's
    certificate (`FeasibilityChecker.edges` with the 4 mm margin) and by even spacing at the
    step the margin covers, every configuration checked (the scheme the certificate replaced)."""
    from workers.planning.planner import MOTION_MARGIN

    checker = FeasibilityChecker(grid, arm, tau=6, motion_margin=MOTION_MARGIN)
    rng = np.random.default_rng(seed)
    a = random_configurations(n_edges, seed)
    b = a + np.c_[rng.normal(0, spread, (n_edges, 6)), rng.normal(0, 30, (n_edges, 3))]
    b[:, 6:] = np.clip(b[:, 6:], 0.0, 100.0)
    ok_a = checker.feasible(a)
    a, b = a[ok_a], b[ok_a]  # edges from a feasible configuration, as the planner's are
    n = even_samples(checker, a, b, np.ones(9), np.inf)  # the margin's step alone
    checker.edges(a[:2], b[:2], n[:2])  # compiled already; warm
    c0 = time.thread_time()
    ok, checked = checker.edges(a, b, n)
    c1 = time.thread_time()
    even = np.empty(len(a), dtype=bool)
    for e in range(len(a)):
        t = np.linspace(0.0, 1.0, int(n[e]))[:, None]
        even[e] = bool(checker.check(a[e] + t * (b[e] - a[e])).feasible.all())
    c2 = time.thread_time()
    return EdgeCost(
        n_edges=len(a),
        feasible=float(ok.mean()),
        disagree=int((ok != even).sum()),
        certified_feasible=float(np.median(checked[ok])),
        certified_infeasible=float(np.median(checked[~ok])),
        even_feasible=float(np.median(n[even])),
        even_infeasible=float(np.median(n[~even])),
        certified_s=(c1 - c0) / len(a),
        even_s=(c2 - c1) / len(a),
    )


@dataclass
class PlannerRun:
    """One planner on one problem: solved, planning time (s; ours: the RRT* search, as the
    OMPL solve), raw path cost, cost after our shortcutting (metric units), whether every edge
    passes `edges_feasible` at our resolution, edge-check calls and seconds (OMPL only)."""

    solved: bool
    seconds: float = np.nan
    raw_cost: float = np.nan
    cost: float = np.nan
    passes: bool = False
    edge_calls: int = 0
    edge_seconds: float = 0.0
    first_solution: float = np.nan


@dataclass
class ProblemRecord:
    """Everything measured on one problem. `reason` is plan_path's failure code, if any;
    `plan_time` (s) is ours excluding setup (IK + search + shortcut), `setup` the distance
    fields. `runs` maps "ours", "RRTstar", "RRTConnect" to their runs (empty when the problem
    has no feasible goal configuration)."""

    scene: str
    seed: int
    goal: str
    n_goals: int = 0
    reason: str = ""
    plan_time: float = np.nan
    setup: float = np.nan
    timings: dict[str, float] = field(default_factory=dict)
    runs: dict[str, PlannerRun] = field(default_factory=dict)

    @property
    def has_goal(self) -> bool:
        return self.n_goals > 0

    @property
    def path_exists(self) -> bool:
        """A path is known to exist: some planner found one."""
        return any(r.solved for r in self.runs.values())


def solve_problem(
    problem: Problem, arm: ArmDescription, planners: tuple[OmplPlanner, ...] = OMPL_PLANNERS
) -> ProblemRecord:
    """Ours through `plan_path`, then each OMPL planner on the same prepared problem with the
    same budget (the whole `time_budget` for its solve alone, which is at least what our search
    had left after setup and IK); every path is shortcut with our `shortcut` for the cost after
    shortcutting, and re-checked with `edges_feasible`."""
    rec = ProblemRecord(problem.scene, problem.seed, problem.goal)
    s = problem.settings
    try:
        prep = prepare(problem, arm)
    except PlanningError as e:
        rec.reason = e.reason
        return rec
    rec.n_goals = len(prep.goals)
    try:
        plan = plan_path(problem.grid, arm, home(), problem.candidates, s)
    except PlanningError as e:
        rec.reason = e.reason
        rec.runs["ours"] = PlannerRun(False)
    else:
        t = plan.timings
        rec.plan_time, rec.setup, rec.timings = t["total"] - t["setup"], t["setup"], dict(t)
        end_is_goal = np.abs(prep.goals - plan.waypoints[-1]).max(axis=1).min() < 1e-9
        if not end_is_goal:
            raise RuntimeError(f"{problem}: plan_path reached a goal the rebuilt problem lacks")
        rec.runs["ours"] = PlannerRun(
            True,
            seconds=t["search"],
            raw_cost=plan.raw_cost,
            cost=plan.cost,
            passes=path_passes(prep, plan.waypoints),
        )
    for name in planners:
        r = plan_ompl(prep, home(), name, s.time_budget, s.refine_iterations)
        run = PlannerRun(
            r.solved,
            seconds=r.seconds,
            edge_calls=r.edge_calls,
            edge_seconds=r.edge_seconds,
            first_solution=r.first_solution,
        )
        if r.path is not None:
            rng = np.random.default_rng(s.seed)
            short = shortcut(
                r.path, prep.checker, prep.w, s.edge_resolution, s.shortcut_rounds, rng
            )
            run.raw_cost, run.cost = r.cost, path_cost(short, prep.w)
            run.passes = path_passes(prep, r.path)
        rec.runs[name] = run
    return rec
