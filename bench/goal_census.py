"""Why goal configurations fail: for each goal candidate, IK from many seeds, and each
converged solution classified by the planner's own checker (rigid links hit something, the soft
segment touches more than tau samples or passes inside a voxel, feasible), with counterfactual
checks that name the cause: the same solution with the grid's unknown voxels counted free
(rigid blocked only by unobserved space), with the goal object's carve 2 cm wider (the soft
tip blocked by the target's own surface), and with the arm's full joint range instead of the
planner's start +- margin. Diagnostics only; the planner never sees any of this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.goals import GoalCandidate
from hyreach.ik import solve_ik
from hyreach.occupancy import FREE, UNKNOWN, OccupancyGrid
from hyreach.se3 import Array
from workers.control.sweep import SweepSpec
from workers.planning.planner import make_checker, planning_bounds, target_balls
from workers.planning.problem import PlannerSettings

N_SEEDS = 96  # as many as the planner's IK rounds draw at most (4 x 24)
WIDER_CARVE = 0.02  # m
MAX_BLAME_CONFIGS = 80  # configurations whose unknown voxels are gathered


@dataclass(frozen=True)
class CandidateCensus:
    """Counts over the IK seeds of one candidate (see the module docstring)."""

    index: int
    position: tuple[float, float, float]
    approach: tuple[float, float, float]
    converged: int  # within the candidate's tolerances, planner bounds
    converged_full: int  # the same with the arm's full joint range
    feasible: int
    feasible_full: int  # feasible among converged_full
    rigid: int  # converged, rigid links hit
    rigid_unknown_only: int  # ... and clear once unknown voxels count free
    soft_tau: int  # rigid clear, soft hits > tau
    soft_inside: int  # rigid clear, soft backbone inside a blocked voxel
    soft_ok_wider_carve: int  # soft failures that pass with the goal carve 2 cm wider
    in_range: int  # feasible and inside the controller's training sweep
    best_position_error_m: float

    def line(self) -> str:
        a = np.round(self.approach, 2).tolist()
        return (
            f"[{self.index}] approach {a}: IK {self.converged} (full range {self.converged_full},"
            f" feasible there {self.feasible_full}), feasible {self.feasible}, in ctrl range "
            f"{self.in_range}; rigid {self.rigid} (unknown-only {self.rigid_unknown_only}), "
            f"soft>tau {self.soft_tau}, soft inside {self.soft_inside} (ok if carve +2cm "
            f"{self.soft_ok_wider_carve}); best pos err {self.best_position_error_m * 100:.1f} cm"
        )


@dataclass(frozen=True)
class Census:
    candidates: list[CandidateCensus]

    def describe(self, indent: str = "") -> str:
        return "\n".join(indent + c.line() for c in self.candidates)

    @property
    def feasible(self) -> int:
        return sum(c.feasible for c in self.candidates)


def unknown_as_free(grid: OccupancyGrid) -> OccupancyGrid:
    """A copy of `grid` with every unknown voxel free (counterfactual, diagnostics only)."""
    states = grid.states.copy()
    states[states == UNKNOWN] = FREE
    return OccupancyGrid(states, grid.origin.copy(), grid.voxel)


def _seeds(start: Array, lower: Array, upper: Array, rng: np.random.Generator) -> Array:
    seeds = lower + rng.random((N_SEEDS, 9)) * (upper - lower)
    seeds[0] = start
    seeds[1:4, :6] = start[:6] + rng.normal(0, 0.2, (3, 6))
    return seeds


def census(
    grid: OccupancyGrid,
    start: Array,
    candidates: list[GoalCandidate],
    settings: PlannerSettings | None = None,
) -> Census:
    """The census of every candidate (one set: the checker carves all their goal objects)."""
    arm = DEFAULT_ARM
    s = settings or PlannerSettings()
    balls = target_balls(candidates, s.carve_margin)
    checker = make_checker(grid, arm, s, balls)
    relaxed = make_checker(unknown_as_free(grid), arm, s, balls)
    wider = make_checker(grid, arm, s, [(c, r + WIDER_CARVE, k + WIDER_CARVE) for c, r, k in balls])
    lower, upper = planning_bounds(arm, start, s)
    lo_c, hi_c = SweepSpec().bounds()
    out = []
    for ci, cand in enumerate(candidates):
        rng = np.random.default_rng(ci)
        p, a = np.asarray(cand.position), np.asarray(cand.approach)
        res = {}
        for name, lo, hi in (
            ("plan", lower, upper),
            ("full", arm.actuation_lower, arm.actuation_upper),
        ):
            u, pe, ae = solve_ik(arm, p, a, _seeds(start, lo, hi, rng), lo, hi)
            ok = (pe <= cand.position_tolerance) & (ae <= cand.angle_tolerance)
            res[name] = (u[ok], float(pe.min()))
        u, best = res["plan"]
        uf, _ = res["full"]
        if len(u):
            chk = checker.check(u)
            rigid = chk.rigid_hits > 0
            soft_bad = ~rigid & ~chk.feasible
            feas = chk.feasible
            rel = relaxed.check(u)
            wid = wider.check(u)
            lo_r, hi_r = lo_c - 0.05, hi_c + 0.05
            in_r = np.all((u >= lo_r) & (u <= hi_r), axis=1)
            counts = (
                int(rigid.sum()),
                int((rigid & (rel.rigid_hits == 0)).sum()),
                int((soft_bad & (chk.soft_hits > s.tau)).sum()),
                int((soft_bad & (chk.soft_inside > 0)).sum()),
                int((soft_bad & wid.feasible).sum()),
                int((feas & in_r).sum()),
                int(feas.sum()),
            )
        else:
            counts = (0,) * 7
        ff = int(checker.feasible(uf).sum()) if len(uf) else 0
        out.append(
            CandidateCensus(
                ci,
                cand.position,
                cand.approach,
                len(u),
                len(uf),
                counts[6],
                ff,
                *counts[:6],
                best,
            )
        )
    return Census(out)


SEGMENT_NAMES = ("base", "shoulder", "upper arm", "forearm", "wrist 1", "wrist 2", "mount")


@dataclass(frozen=True)
class UnknownBlame:
    """Where unobserved voxels block the rigid links of goal configurations that would be
    feasible were those voxels free: per link segment, how many configurations it blocks; the
    unknown voxels within the blocked samples' needs (centres (N, 3) m) and how many of the
    (first `MAX_BLAME_CONFIGS`) configurations each blocks (N,); the target (3,) m."""

    configs: int
    by_segment: dict[str, int]
    voxels: Array
    votes: Array
    target: Array

    def describe(self, indent: str = "") -> str:
        if not self.configs:
            return indent + "unknown voxels block no goal configuration"
        v = self.voxels
        d = np.linalg.norm(v - self.target, axis=1)
        lo, hi = v.min(0).round(2).tolist(), v.max(0).round(2).tolist()
        segs = ", ".join(
            f"{k} {n}" for k, n in sorted(self.by_segment.items(), key=lambda x: -x[1])
        )
        return (
            f"{indent}unknown voxels block {self.configs} goal configurations (rigid links: "
            f"{segs}); {len(v)} distinct unknown voxels, box {lo}..{hi} m, centroid "
            f"{v.mean(0).round(3).tolist()}, {np.median(d) * 100:.0f} cm (median) from the "
            f"target, {(v[:, 2] > self.target[2]).mean() * 100:.0f} % above it; " + self.hot_spot()
        )

    def hot_spot(self, share: float = 0.5) -> str:
        """The voxels that block at least `share` of the most-blocked voxel's configurations:
        where a next-best view would free the most goal configurations at once."""
        hot = self.voxels[self.votes >= share * self.votes.max()]
        d = np.linalg.norm(hot.mean(0) - self.target)
        return (
            f"hot spot ({len(hot)} voxels blocking >= {share:.0%} of the most): box "
            f"{hot.min(0).round(2).tolist()}..{hot.max(0).round(2).tolist()} m, centroid "
            f"{hot.mean(0).round(3).tolist()} ({d * 100:.0f} cm from the target)"
        )


def unknown_blame(
    grid: OccupancyGrid,
    start: Array,
    candidates: list[GoalCandidate],
    settings: PlannerSettings | None = None,
) -> UnknownBlame:
    """IK over every candidate (as `census`), then for the solutions that are infeasible only
    because unknown voxels count as occupied for the rigid links: which rigid samples those
    voxels block and where the voxels are (what a next-best view would have to clear)."""
    arm = DEFAULT_ARM
    s = settings or PlannerSettings()
    balls = target_balls(candidates, s.carve_margin)
    checker = make_checker(grid, arm, s, balls)
    relaxed = make_checker(unknown_as_free(grid), arm, s, balls)
    lower, upper = planning_bounds(arm, start, s)
    sols = []
    for ci, cand in enumerate(candidates):
        rng = np.random.default_rng(ci)
        p, a = np.asarray(cand.position), np.asarray(cand.approach)
        u, pe, ae = solve_ik(arm, p, a, _seeds(start, lower, upper, rng), lower, upper)
        u = u[(pe <= cand.position_tolerance) & (ae <= cand.angle_tolerance)]
        if len(u):
            sols.append(u[~checker.feasible(u) & relaxed.feasible(u)])
    u = np.concatenate(sols) if sols else np.zeros((0, 9))
    target = np.asarray(candidates[0].target or candidates[0].position, dtype=float)
    if not len(u):
        return UnknownBlame(0, {}, np.zeros((0, 3)), np.zeros(0, dtype=int), target)
    pts, need, seg = checker.rigid_samples(u)  # (B, R, 3), (R,), (R,)
    # a sample is blocked by unknown space alone when its clearance counting unknown as
    # occupied is below its need but counting it free is not (nearest-voxel lookups)
    shape = np.asarray(grid.shape)
    idx_all = np.clip(grid.index(pts)[0], 0, shape - 1)
    c_occ = grid.clearance("occupied")[idx_all[..., 0], idx_all[..., 1], idx_all[..., 2]]
    c_free = grid.clearance("free")[idx_all[..., 0], idx_all[..., 1], idx_all[..., 2]]
    culprit = (c_occ < need[None]) & (c_free >= need[None] - grid.voxel)  # (B, R)
    unknown = grid.states == UNKNOWN
    by_seg: dict[str, int] = {}
    found: dict[tuple[int, int, int], set[int]] = {}
    r_max = int(np.ceil(need.max() / grid.voxel))
    off = np.stack(np.meshgrid(*[np.arange(-r_max, r_max + 1)] * 3, indexing="ij"), -1)
    off = off.reshape(-1, 3)
    for b in range(len(u)):
        for name in {SEGMENT_NAMES[seg[i]] for i in np.flatnonzero(culprit[b])}:
            by_seg[name] = by_seg.get(name, 0) + 1
    for b, i in zip(*np.nonzero(culprit[:MAX_BLAME_CONFIGS]), strict=True):
        idx = grid.index(pts[b, i])[0] + off
        idx = idx[np.all((idx >= 0) & (idx < shape), axis=1)]
        idx = idx[unknown[idx[:, 0], idx[:, 1], idx[:, 2]]]
        near = np.linalg.norm(grid.centers(idx) - pts[b, i], axis=1) <= need[i]
        for key in map(tuple, idx[near].tolist()):
            found.setdefault(key, set()).add(int(b))
    keys = sorted(found)
    vox = grid.centers(np.array(keys)) if keys else np.zeros((0, 3))
    votes = np.array([len(found[k]) for k in keys], dtype=int)
    return UnknownBlame(len(u), by_seg, vox, votes, target)


def all_directions(target: Array, radius: float, n_dirs: int = 64) -> list[GoalCandidate]:
    """Stand-off candidates (1 cm off the surface) from every direction not below the object's
    centre, whatever the grid says: the blame analysis asks where unknown voxels would block
    the arm from ANY approach, not only from those perception offered."""
    from hyreach.approach import sphere_directions

    dirs = sphere_directions(n_dirs)
    dirs = dirs[dirs[:, 2] > -0.2]
    t = np.asarray(target, dtype=float)
    return [
        GoalCandidate(
            position=tuple(t + d * (radius + 0.01)),
            approach=tuple(-d),
            target=tuple(t),
            target_radius=float(radius),
        )
        for d in dirs
    ]
