"""Planning benchmarks (issue 4): collision-checking throughput of the hybrid backbone, planning
time and success per scene, and the same problems planned by OMPL's RRTstar and RRTConnect.

    python -m bench.planning_bench [--quick] [--no-write]
"""

from __future__ import annotations

import os
import time

import numpy as np

from bench.planning_measure import (
    OMPL_PLANNERS,
    ProblemRecord,
    edge_cost,
    solve_problem,
    throughput,
)
from bench.planning_ompl import callback_overhead
from bench.planning_problems import SCENES, prepare, problems
from bench.report import machine_line, pct, section_main
from hyreach import DEFAULT_ARM
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.planning.checker import FeasibilityChecker
from workers.planning.planner import MOTION_MARGIN
from workers.planning.problem import PlannerSettings

COMMAND = "python -m bench.planning_bench"
GOAL_RATE = 1_000_000  # configurations/s batched on one core
GOAL_MEDIAN = 0.050  # s on clutter
GOAL_SUCCESS = 0.95


def _med(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def _p95(values: list[float]) -> float:
    return pct(values, 95) if values else float("nan")


def _ms(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{x * 1000:.1f}"


def _f(x: float, digits: int = 2) -> str:
    return "-" if not np.isfinite(x) else f"{x:.{digits}f}"


def throughput_section(quick: bool) -> list[str]:
    """Rows for checks/s per core, tube and points, single and batched, on clutter seed 0."""
    grid = ground_truth_grid(instantiate(load_scene("clutter"), 0))
    n_single, n_batch = (2_000, 100_000) if quick else (20_000, 1_000_000)
    rows = []
    for mode in ("tube", "points"):
        for batch, n in ((1, n_single), (1_000, n_batch), (100_000, n_batch)):
            rows.append(throughput(grid, DEFAULT_ARM, mode, batch, n, repeats=3 if quick else 5))
    chk = FeasibilityChecker(grid, DEFAULT_ARM)
    n_rigid, n_soft = chk.n_rigid_samples, DEFAULT_ARM.backbone.n_soft
    best = max(r.cpu_rate for r in rows if r.batch == 100_000 and r.mode == "tube")
    lines = [
        "### Collision-checking throughput (clutter scene, seed 0, 1 cm grid)",
        "",
        f"Configurations around HOME (joints +-0.8 rad, pressures 0..100 kPa). Per configuration "
        f"the checker runs the rigid FK (6 DH frames + mount) and the CC shape from the pressures, "
        f"then looks up {n_rigid} rigid capsule samples (spheres every <= 2 cm along links 1-6 and "
        f"the mount, each against its capsule radius + half-spacing + half a voxel diagonal, read "
        f"by trilinear interpolation; no motion margin here: the planner's "
        f"{MOTION_MARGIN * 1000:.0f} mm costs nothing per lookup) and the {n_soft} soft backbone "
        f"samples on the CC arc: at most {n_rigid + n_soft} distance-field lookups. Both are read "
        f"in chunks (<= 12 cm of a link, <= 5 cm of arc) whose middle is read first: a chunk "
        f"clear by more than its samples' needs plus the field's slope bound over its half "
        f"length is skipped whole, and `feasible` stops once the verdict is decided (the first "
        f"rigid hit, the contact beyond tau). 'tube': a soft sample touches within the "
        f"segment's radius and may never lie inside a voxel; 'points' (the paper's Eq. 2): a soft "
        f"sample counts when inside an occupied voxel. Single = one `feasible` call per "
        f"configuration (the public wrapper's validation included); rates per core: numba runs "
        f"single-threaded, the CPU column divides by this thread's CPU time (robust to the other "
        f"tenants of this shared machine), the wall column by wall time. Medians of "
        f"{3 if quick else 5} runs.",
        "",
        "| mode | configurations per call | configs/s (CPU time) | configs/s (wall) | feasible |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        label = "1 (one call each)" if r.batch == 1 else f"{r.batch:,}"
        lines.append(
            f"| {r.mode} | {label} | {r.cpu_rate:,.0f} | {r.wall_rate:,.0f} | "
            f"{r.feasible_fraction:.0%} |"
        )
    met = "met" if best >= GOAL_RATE else "**not met**"
    lines += [
        "",
        f"Goal >= {GOAL_RATE:,} configurations/s batched on one core: {met} "
        f"({best:,.0f}/s per CPU-second, tube mode, 100k per call).",
    ]
    return lines


def edge_section(quick: bool) -> list[str]:
    """Configurations per edge and time: the clearance certificate against even spacing."""
    grid = ground_truth_grid(instantiate(load_scene("clutter"), 0))
    r = edge_cost(grid, DEFAULT_ARM, 300 if quick else 3000)
    return [
        "### Edge checking (clutter scene, seed 0)",
        "",
        f"{r.n_edges:,} random edges from feasible configurations around HOME (the other end a "
        "normal step of 0.25 rad per joint and 30 kPa per chamber), tau 6, the planner's "
        f"{MOTION_MARGIN * 1000:.0f} mm margin. Certified: `FeasibilityChecker.edges`, "
        "conservative advancement on the clearance field from both ends (docs/PLANNING.md). "
        "Even: every configuration at the spacing the margin covers (the scheme the certificate "
        "replaced), all checked. Configurations per edge are medians; time is CPU time per "
        "edge (this thread).",
        "",
        "| scheme | configs per feasible edge | configs per infeasible edge | us per edge |",
        "| --- | --- | --- | --- |",
        f"| certified | {r.certified_feasible:.0f} | {r.certified_infeasible:.0f} | "
        f"{r.certified_s * 1e6:.0f} |",
        f"| even | {r.even_feasible:.0f} | {r.even_infeasible:.0f} | {r.even_s * 1e6:.0f} |",
        "",
        f"Feasible: {r.feasible:.0%} of the edges; the two schemes disagree on {r.disagree} "
        f"(ratio of time per edge, even / certified: {r.even_s / r.certified_s:.1f}).",
    ]


def _scene_records(scene: str, seeds: range) -> list[ProblemRecord]:
    out = []
    for problem in problems(scene, seeds):
        rec = solve_problem(problem, DEFAULT_ARM)
        out.append(rec)
        runs = " ".join(
            f"{k}={'ok' if v.solved else 'FAIL'}:{_ms(v.seconds)}ms" for k, v in rec.runs.items()
        )
        print(f"# {scene} seed {rec.seed} {rec.goal}: {rec.reason or 'ok'} {runs}", flush=True)
    return out


def planning_section(records: dict[str, list[ProblemRecord]], n_seeds: int) -> list[str]:
    """Per scene: ours (plan_path) time, setup, success, costs."""
    s = PlannerSettings()
    lines = [
        f"### Planning time and success (`plan_path`, {n_seeds} seeds per scene)",
        "",
        f"Scene instance seed = planner seed; every goal object of each instance; goal "
        f"candidates from `approach_candidates` (towards (0.3, 0, 0.5)); start HOME; default "
        f"settings (tube, tau {s.tau}, budget {s.time_budget:.0f} s, step {s.step}, edge "
        f"resolution {s.edge_resolution}). 'Path exists' = at least one feasible goal "
        f"configuration and some planner (ours, OMPL RRTstar or RRTConnect) found a path. "
        f"Planning time = `timings['total'] - timings['setup']` (IK + search + shortcut), over "
        f"solved problems; setup (the checker's distance fields, carved per goal object) apart.",
        "",
        "| scene | problems | no goal config | path exists | ours solved | success where a "
        "path exists | planning ms median | p95 | IK ms median | search ms median | shortcut ms "
        "median | setup ms median | cost raw (median) | cost shortcut (median) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    verdict = ""
    for scene, recs in records.items():
        exists = [r for r in recs if r.path_exists]
        ok = [r for r in recs if "ours" in r.runs and r.runs["ours"].solved]
        t = [r.plan_time for r in ok]
        rate = len(ok) / len(exists) if exists else float("nan")
        lines.append(
            f"| {scene} | {len(recs)} | {sum(not r.has_goal for r in recs)} | {len(exists)} | "
            f"{len(ok)} | {rate:.0%} | {_ms(_med(t))} | {_ms(_p95(t))} | "
            f"{_ms(_med([r.timings['ik'] for r in ok]))} | "
            f"{_ms(_med([r.runs['ours'].seconds for r in ok]))} | "
            f"{_ms(_med([r.timings['shortcut'] for r in ok]))} | "
            f"{_ms(_med([r.setup for r in ok]))} | "
            f"{_f(_med([r.runs['ours'].raw_cost for r in ok]))} | "
            f"{_f(_med([r.runs['ours'].cost for r in ok]))} |"
        )
        if scene == "clutter":
            verdict = (
                f"Goal median <= {GOAL_MEDIAN * 1000:.0f} ms on clutter: "
                f"{'met' if _med(t) <= GOAL_MEDIAN else '**not met**'} ({_ms(_med(t))} ms "
                f"excluding setup). "
            )
    worst = min(
        (
            sum(r.runs.get("ours") is not None and r.runs["ours"].solved for r in recs)
            / max(1, sum(r.path_exists for r in recs))
            for recs in records.values()
        ),
        default=float("nan"),
    )
    verdict += (
        f"Goal success >= {GOAL_SUCCESS:.0%} where a path exists: "
        f"{'met' if worst >= GOAL_SUCCESS else '**not met**'} in every scene (worst {worst:.0%})."
    )
    return [*lines, "", verdict]


def ompl_section(records: dict[str, list[ProblemRecord]], overhead: dict[str, float]) -> list[str]:
    """Per scene and planner: success, time, cost, ratios ours/OMPL, path re-checks."""
    lines = [
        "### Side by side with OMPL 2.0 (same problems, same run)",
        "",
        "Same start, the same goal configurations (`goal_configurations` as `plan_path` draws "
        "them), the same `FeasibilityChecker` (`make_checker`, goal objects carved, "
        f"{MOTION_MARGIN * 1000:.0f} mm motion margin), the same bounds (`planning_bounds`) "
        "and metric (coordinates scaled by "
        "`metric_weights`, so OMPL's Euclidean distance and path length are ours). Edges: a "
        "Python `ompl.base.MotionValidator` calling `edges_feasible`, so edge checking is "
        "identical (one edge per call; ours batches a node's neighbour edges): each edge is "
        "certified by conservative advancement on the clearance field, walked from both ends in "
        "steps as long as the clearance of the last checked configuration allows. "
        "Range = our step 0.25; RRTstar goal bias 0.1 (ours), its other settings OMPL's defaults "
        "(k-nearest, delayed collision checking); RRTstar stops 40 iterations after its first "
        "solution, as ours does, RRTConnect at its first. Budget: the full 2 s for OMPL's solve "
        "alone (ours had 2 s minus setup and IK). Time = our RRT* search "
        "(`timings['search']`) vs OMPL's `solve`. Cost after shortcut = our `shortcut` applied to "
        "every planner's path. Ratios: median over problems both solved of ours/OMPL. Re-check: "
        "every edge of the path (for ours, of its densified waypoints) sampled evenly, at our "
        "resolution and at the spacing the motion margin covers, against the needs the margin "
        "protects (`path_passes`), independently of the certificate: a failure there means the "
        "certificate let an infeasible motion through.",
        "",
        "| scene | planner | solved / with goal config | time ms median | p95 | cost raw median | "
        "cost shortcut median | time ours/OMPL | cost ours/OMPL (shortcut) | raw cost "
        "ours/OMPL | paths passing our re-check | time in Python edge callback |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for scene, recs in records.items():
        have = [r for r in recs if r.has_goal]
        for name in ("ours", *OMPL_PLANNERS):
            runs = [r.runs[name] for r in have if name in r.runs]
            ok = [x for x in runs if x.solved]
            both = [r for r in have if r.runs["ours"].solved and r.runs[name].solved]
            tr = [r.runs["ours"].seconds / r.runs[name].seconds for r in both]
            cr = [r.runs["ours"].cost / r.runs[name].cost for r in both]
            rr = [r.runs["ours"].raw_cost / r.runs[name].raw_cost for r in both]
            cb = sum(x.edge_seconds for x in runs) / max(1e-12, sum(x.seconds for x in runs))
            lines.append(
                f"| {scene} | {name} | {len(ok)} / {len(have)} | "
                f"{_ms(_med([x.seconds for x in ok]))} | {_ms(_p95([x.seconds for x in ok]))} | "
                f"{_f(_med([x.raw_cost for x in ok]))} | {_f(_med([x.cost for x in ok]))} | "
                + (
                    "1 | 1 | 1 | "
                    if name == "ours"
                    else f"{_f(_med(tr))} | {_f(_med(cr))} | {_f(_med(rr))} | "
                )
                + f"{sum(x.passes for x in ok)} / {len(ok)} | "
                + ("-" if name == "ours" else f"{cb:.0%}")
                + " |"
            )
    trampoline = (overhead["python_noop"] - overhead["cxx"]) * 1e6
    calls = [x.edge_calls for recs in records.values() for r in recs for x in r.runs.values()]
    per_call = sum(
        x.edge_seconds for recs in records.values() for r in recs for x in r.runs.values()
    ) / max(1, sum(calls))
    lines += [
        "",
        f"Python-callback overhead OMPL pays per state check, measured in OMPL's own C++ loop "
        f"(`SpaceInformation.probabilityOfValidState`, clutter seed 0 problem bounds): C++ "
        f"all-valid checker {overhead['cxx'] * 1e6:.2f} us/state, trivial Python callable "
        f"{overhead['python_noop'] * 1e6:.2f} us/state (so {trampoline:.2f}"
        f" us of C++ -> Python trampoline), a Python callable running our checker on the one "
        f"state {overhead['python_checker'] * 1e6:.1f} us/state (state -> numpy, the checker's "
        f"wrapper, one kernel call), against {1e6 / overhead['batched_rate']:.2f} us/config "
        f"batched. Per motion check OMPL spent {per_call * 1e6:.0f} us in the Python validator "
        f"(median {int(np.median(calls)) if calls else 0} calls per solve).",
    ]
    return lines


def run(quick: bool) -> str:
    """The whole section's markdown."""
    n_seeds = 2 if quick else 20
    seeds = range(n_seeds)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    lines = [
        "## Planning (issue 4)",
        "",
        machine_line(),
        "",
        f"Command: `nice -n 5 {COMMAND}{' --quick' if quick else ''}` (load average at start "
        f"{load:.1f} on 2 cores: a shared machine, so medians, ratios and CPU-time rates).",
        "",
    ]
    lines += throughput_section(quick)
    lines += ["", *edge_section(quick)]
    records = {scene: _scene_records(scene, seeds) for scene in SCENES}
    prep = next(prepare(p, DEFAULT_ARM) for p in problems("clutter", range(50)) if p.candidates)
    overhead = callback_overhead(prep, 5_000 if quick else 20_000)
    batched = throughput(
        prep.checker.grid, DEFAULT_ARM, "tube", 100_000, 100_000, repeats=3
    ).cpu_rate
    overhead["batched_rate"] = batched
    lines += ["", *planning_section(records, n_seeds), "", *ompl_section(records, overhead)]
    lines += ["", f"_Whole run: {time.perf_counter() - t0:.0f} s._"]
    return "\n".join(lines)


def main() -> None:
    section_main("planning", __doc__, run)


if __name__ == "__main__":
    main()
