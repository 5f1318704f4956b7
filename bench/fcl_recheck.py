"""Self-collision and the fcl re-check: the planning benchmark's problems planned with
`plan_path`, every returned plan re-checked with FCL (`workers.planning.fcl_check`), and the
throughput of the FCL check next to the compiled checker's, in one run.

    python -m bench.fcl_recheck [--quick] [--no-write]
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bench.planning_problems import SCENES, home, problems, random_configurations
from bench.report import machine_line, section_main
from hyreach import DEFAULT_ARM
from hyreach.se3 import Array
from hyreach.self_collision import SelfCollision
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import even_samples
from workers.planning.fcl_check import FclChecker
from workers.planning.planner import make_checker, metric_weights, plan_path, target_balls
from workers.planning.problem import PlanningError

COMMAND = "python -m bench.fcl_recheck"


@dataclass
class SceneTally:
    """Per scene: problems, plans returned, plans FCL passes, configurations re-checked, what
    FCL found on them (rigid hits, self-collisions, samples inside voxels, the most contacts)
    and where the two checkers' verdicts differ."""

    problems: int = 0
    plans: int = 0
    passed: int = 0
    configs: int = 0
    rigid_hits: int = 0
    self_hits: int = 0
    inside: int = 0
    max_contacts: int = 0
    max_numba_contacts: int = 0
    disagree: int = 0
    failures: list[str] = field(default_factory=list)


def plan_samples(checker: FeasibilityChecker, waypoints: Array, w: Array, res: float) -> Array:
    """Configurations (N, 9) along a plan's densified waypoints (K, 9): every edge evenly
    sampled at the spacing `path_passes` uses (no farther apart than `res` metric units, nor
    than the motion margin covers)."""
    if len(waypoints) < 2:
        return np.asarray(waypoints, dtype=float)
    a, b = waypoints[:-1], waypoints[1:]
    n = even_samples(checker, a, b, w, res)
    return np.concatenate(
        [a[e] + np.linspace(0.0, 1.0, int(k))[:, None] * (b[e] - a[e]) for e, k in enumerate(n)]
    )


def recheck_scene(scene: str, seeds: range, timing: dict[str, float]) -> SceneTally:
    """Plan every problem of `scene` (seeds), re-check each returned plan with FCL (the plan's
    checker settings: goal objects carved, tau, tube) and with the compiled checker (without
    the margin, as `path_passes` does), timing both into `timing`."""
    tally = SceneTally()
    for problem in problems(scene, seeds):
        tally.problems += 1
        s = problem.settings
        try:
            plan = plan_path(problem.grid, DEFAULT_ARM, home(), problem.candidates, s)
        except PlanningError as e:
            print(f"# {scene} seed {problem.seed} {problem.goal}: {e.reason}", flush=True)
            continue
        tally.plans += 1
        checker = make_checker(
            problem.grid, DEFAULT_ARM, s, target_balls(problem.candidates, s.carve_margin)
        )
        fcl_checker = FclChecker.from_checker(checker)
        u = plan_samples(checker, plan.waypoints, metric_weights(DEFAULT_ARM, s), s.edge_resolution)
        checker.check(u[:2], margin=False)  # compiled already; warm
        c0 = time.thread_time()
        ours = checker.check(u, margin=False)
        c1 = time.thread_time()
        got = fcl_checker.check(u)
        c2 = time.thread_time()
        timing["numba_s"] += c1 - c0
        timing["fcl_s"] += c2 - c1
        timing["configs"] += len(u)
        ok = bool(got.feasible.all())
        tally.passed += ok
        tally.configs += len(u)
        tally.rigid_hits += int((got.rigid_hits > 0).sum())
        tally.self_hits += int(got.self_collides.sum())
        tally.inside += int((got.soft_inside > 0).sum())
        tally.max_contacts = max(tally.max_contacts, int(got.soft_hits.max()))
        tally.max_numba_contacts = max(tally.max_numba_contacts, int(ours.soft_hits.max()))
        tally.disagree += int((got.feasible != ours.feasible).sum())
        if not ok:
            bad = int(np.flatnonzero(~got.feasible)[0])
            tally.failures.append(
                f"{scene} seed {problem.seed} {problem.goal}: configuration {bad} of {len(u)} "
                f"(FCL: rigid {got.rigid_hits[bad]}, contacts {got.soft_hits[bad]} of tau "
                f"{s.tau}, inside {got.soft_inside[bad]}, self {bool(got.self_collides[bad])}; "
                f"ours: contacts {ours.soft_hits[bad]})"
            )
        print(
            f"# {scene} seed {problem.seed} {problem.goal}: {len(u)} configurations, "
            f"FCL {'pass' if ok else 'FAIL'}",
            flush=True,
        )
    return tally


@dataclass(frozen=True)
class Agreement:
    """FCL against the compiled checker on random configurations around HOME: how many, how
    many have rigid hits by each, by FCL but not ours (must be 0), by ours but not by FCL on
    links grown by our margin bound (must be 0), self-collision and verdict agreement."""

    n: int
    rigid_fcl: int
    rigid_ours: int
    rigid_fcl_only: int
    rigid_beyond_band: int
    band: float
    self_agree: int
    feasible_agree: int


def agreement(n: int) -> Agreement:
    """Rigid hits, self-collision and verdicts of both on n random configurations in clutter
    seed 0 (tau 6, the planner's soft policy)."""
    grid = ground_truth_grid(instantiate(load_scene("clutter"), 0))
    checker = FeasibilityChecker(grid, DEFAULT_ARM, tau=6, soft_unknown="free")
    u = random_configurations(n, 7)
    ours, got = checker.check(u), FclChecker.from_checker(checker).check(u)
    band = 0.02 / 2 + 4 * grid.voxel * np.sqrt(3) / 2 + 0.001  # half spacing, 4 half diagonals
    grown = FclChecker.from_checker(checker, inflate=band).check(u)
    return Agreement(
        n,
        int((got.rigid_hits > 0).sum()),
        int((ours.rigid_hits > 0).sum()),
        int(((got.rigid_hits > 0) & (ours.rigid_hits == 0)).sum()),
        int(((ours.rigid_hits > 0) & (grown.rigid_hits == 0)).sum()),
        band,
        int((got.self_collides == ours.self_collides).sum()),
        int((got.feasible == ours.feasible).sum()),
    )


def _rate(fn: Callable[[Array], object], u: Array, repeats: int) -> float:
    """Configurations per CPU-second (median of `repeats`) of `fn(u)`."""
    times = []
    for _ in range(repeats):
        c0 = time.thread_time()
        fn(u)
        times.append(time.thread_time() - c0)
    return len(u) / float(np.median(times))


def self_section(quick: bool) -> list[str]:
    """The self-collision model: its pairs, home, how often random configurations collide and
    what it costs the checker."""
    sc = SelfCollision(DEFAULT_ARM)
    rules: dict[str, int] = {}
    for why in sc.excluded.values():
        rules[why] = rules.get(why, 0) + 1
    n_caps = len(sc.radii)
    home_check = sc.check(home())
    a, b = home_check.pair[0]
    u = random_configurations(20_000 if quick else 200_000, 0)
    hits = sc.check(u)
    by_pair: dict[str, int] = {}
    for i, j in hits.pair[hits.collides]:
        key = f"{sc.names[i]} / {sc.names[j]}"
        by_pair[key] = by_pair.get(key, 0) + 1
    top = sorted(by_pair.items(), key=lambda kv: -kv[1])[:5]
    grid = ground_truth_grid(instantiate(load_scene("clutter"), 0))
    on, off = (FeasibilityChecker(grid, DEFAULT_ARM, self_collision=x) for x in (True, False))
    for c in (on, off):
        c.feasible(u[:2])
    sc.check(u[:2], exact=False)
    reps = 3 if quick else 5
    rate_on = _rate(on.feasible, u, reps)
    rate_off = _rate(off.feasible, u, reps)
    rate_self = _rate(lambda x: sc.check(x, exact=False), u, reps)
    feas_on, feas_off = on.feasible(u).mean(), off.feasible(u).mean()
    return [
        "### The self-collision model (`hyreach.self_collision`)",
        "",
        f"{n_caps} capsules: the 7 rigid polyline segments (base column, upper arm, forearm, "
        f"wrists 1-3, mount) with the backbone's link radii, and {sc.n_soft} chords of the CC "
        f"arc, each of the segment's radius plus the largest chord-to-arc gap "
        f"({(sc.radii[-1] - DEFAULT_ARM.soft.radius) * 1000:.1f} mm). Of the "
        f"{n_caps * (n_caps - 1) // 2} pairs, {len(sc.pairs)} are checked; excluded: "
        + ", ".join(f"{k} {v}" for k, v in sorted(rules.items()))
        + " (rules in the module docstring). At HOME the least clearance is "
        f"{home_check.clearance[0] * 1000:.0f} mm ({sc.names[a]} / {sc.names[b]}). Of "
        f"{len(u):,} random configurations around HOME (joints +-0.8 rad, pressures 0..100 "
        f"kPa, as the planning benchmark draws them) {hits.collides.mean():.1%} self-collide; "
        "closest pairs: " + ", ".join(f"{k} {v:,}" for k, v in top) + ".",
        "",
        f"Cost, clutter seed 0, tube, `feasible` on {len(u):,} configurations per call "
        f"(configurations per CPU-second, median of {reps}):",
        "",
        "| check | configs/s | feasible |",
        "| --- | --- | --- |",
        f"| `FeasibilityChecker`, self-collision on (the default) | {rate_on:,.0f} | "
        f"{feas_on:.0%} |",
        f"| `FeasibilityChecker`, self-collision off | {rate_off:,.0f} | {feas_off:.0%} |",
        f"| `SelfCollision.check` alone (its own FK; verdict only) | {rate_self:,.0f} | - |",
    ]


def run(quick: bool) -> str:
    """The whole section's markdown."""
    n_seeds = 2 if quick else 20
    seeds = range(n_seeds)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    lines = [
        "## Self-collision and the fcl re-check",
        "",
        machine_line(),
        "",
        f"Command: `nice -n 5 {COMMAND}{' --quick' if quick else ''}` (load average at start "
        f"{load:.1f} on 2 cores: a shared machine, so medians and CPU-time rates).",
        "",
        *self_section(quick),
        "",
    ]
    timing = {"numba_s": 0.0, "fcl_s": 0.0, "configs": 0.0}
    tallies = {scene: recheck_scene(scene, seeds, timing) for scene in SCENES}
    lines += [
        f"### Every returned plan re-checked with FCL ({n_seeds} seeds per scene)",
        "",
        "The planning benchmark's problems (`bench.planning_problems`: every goal object of "
        "each instance, ground-truth grid, start HOME, default settings: tube, tau 6, goal "
        "objects carved) planned by `plan_path`. Each plan's densified waypoints and the "
        "motion between them, sampled evenly as `path_passes` samples it, are re-checked by "
        "`workers.planning.fcl_check.FclChecker` with the plan's checker settings: the links "
        "as `fcl.Capsule`s against an `fcl.OcTree` of the blocked voxels (built from an "
        "octomap binary stream), the soft samples as spheres, the self-collision capsules "
        "against each other. A plan passes when every configuration does: no rigid link "
        "touching a voxel, at most tau contacts, no soft sample inside a voxel, no "
        "self-collision. 'Disagree' counts configurations where FCL's verdict differs from "
        "the compiled checker's (`check(margin=False)`).",
        "",
        "| scene | problems | plans | pass FCL | configurations | FCL rigid hits | FCL "
        "self-collisions | FCL samples inside | most contacts FCL / ours | disagree |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for scene, t in tallies.items():
        lines.append(
            f"| {scene} | {t.problems} | {t.plans} | {t.passed} / {t.plans} | {t.configs:,} | "
            f"{t.rigid_hits} | {t.self_hits} | {t.inside} | {t.max_contacts} / "
            f"{t.max_numba_contacts} | {t.disagree} |"
        )
    failures = [f for t in tallies.values() for f in t.failures]
    if failures:
        lines += ["", "Plans FCL refuses:", "", *[f"- {f}" for f in failures]]
    agree = agreement(500 if quick else 2000)
    fcl_rate = timing["configs"] / max(timing["fcl_s"], 1e-12)
    numba_rate = timing["configs"] / max(timing["numba_s"], 1e-12)
    lines += [
        "",
        f"Throughput on the same {int(timing['configs']):,} re-checked configurations "
        f"(per CPU-second, this run): `FclChecker.check` {fcl_rate:,.0f} configs/s, "
        f"`FeasibilityChecker.check` {numba_rate:,.0f} configs/s (exact counts, batched per "
        f"plan): {numba_rate / fcl_rate:,.0f} times as fast.",
        "",
        f"Agreement on {agree.n:,} random configurations around HOME (clutter seed 0, tau 6): "
        f"rigid hits by FCL {agree.rigid_fcl}, by ours {agree.rigid_ours}, by FCL but not ours "
        f"{agree.rigid_fcl_only}. Ours is conservative; every hit of ours that FCL does not "
        f"find lies within our margin bound: FCL on links grown by {agree.band * 1000:.0f} mm "
        "(half a sample spacing, four half voxel diagonals, 1 mm) finds all but "
        f"{agree.rigid_beyond_band}. Self-collision verdicts agree on {agree.self_agree:,}, "
        f"feasibility verdicts on {agree.feasible_agree:,}.",
        "",
        f"_Whole run: {time.perf_counter() - t0:.0f} s._",
    ]
    return "\n".join(lines)


def main() -> None:
    section_main("fcl_recheck", __doc__, run)


if __name__ == "__main__":
    main()
