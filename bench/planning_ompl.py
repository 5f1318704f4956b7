"""OMPL (2.x, nanobind bindings) on the planner's own problems, for a side-by-side benchmark.

The state space is R^9 with every coordinate scaled by the planner's metric weights (x = u * w),
so OMPL's Euclidean distance and path length equal ours. Edges are checked by a Python
`MotionValidator` that calls `workers.planning.edges.edges_feasible` with our checker, metric and
edge resolution: the edge checking is the planner's own, call for call, one edge per call (our
RRT* batches all of a node's neighbour edges into one call; OMPL cannot).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from bench.planning_problems import Prepared
from hyreach.se3 import Array
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible, even_samples, path_cost

OmplPlanner = Literal["RRTstar", "RRTConnect"]
DIM = 9

ou.setLogLevel(ou.LOG_WARN)


def _values(state: ob.State) -> list[float]:
    return [state[i] for i in range(DIM)]


class EdgeValidator(ob.MotionValidator):
    """OMPL motion validator that checks an edge (scaled states) with `edges_feasible`;
    counts its calls and the wall time spent inside them."""

    def __init__(
        self, si: ob.SpaceInformation, checker: FeasibilityChecker, w: Array, resolution: float
    ) -> None:
        super().__init__(si)
        self.checker, self.w, self.resolution = checker, np.asarray(w, float), resolution
        self.calls = 0
        self.seconds = 0.0

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # OMPL's method name
        t0 = time.perf_counter()
        a = np.asarray(_values(s1)) / self.w
        b = np.asarray(_values(s2)) / self.w
        ok = bool(edges_feasible(self.checker, a, b, self.w, self.resolution)[0])
        self.calls += 1
        self.seconds += time.perf_counter() - t0
        return ok


class StateChecker:
    """OMPL state validity callable (a scaled state -> our checker on one configuration)."""

    def __init__(self, checker: FeasibilityChecker, w: Array) -> None:
        self.checker, self.w = checker, np.asarray(w, float)
        self.calls = 0

    def __call__(self, state: ob.State) -> bool:
        self.calls += 1
        return bool(self.checker.feasible(np.asarray(_values(state)) / self.w)[0])


@dataclass(frozen=True)
class OmplResult:
    """One OMPL solve: whether an exact solution was found, the path (K, 9) in actuations (or
    None), its cost (metric units), solve wall time (s), time to the first solution (s), the
    planner's iterations (-1 for RRTConnect), the motion validator's calls and seconds, and the
    state checker's calls."""

    solved: bool
    path: Array | None
    cost: float
    seconds: float
    first_solution: float
    iterations: int
    edge_calls: int
    edge_seconds: float
    state_calls: int


def _space(prep: Prepared) -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(DIM)
    bounds = ob.RealVectorBounds(DIM)
    lo, hi = prep.lower * prep.w, prep.upper * prep.w
    for i in range(DIM):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    return space


def _state(si: ob.SpaceInformation, space: ob.RealVectorStateSpace, x: Array) -> ob.State:
    st = si.allocState()
    space.copyFromReals(st, [float(v) for v in x])
    return st


def plan_ompl(
    prep: Prepared, start: Array, planner: OmplPlanner, budget: float, refine_iterations: int
) -> OmplResult:
    """Plan `start` (9,) -> any of `prep.goals` with OMPL's `planner` within `budget` s.
    RRTstar keeps improving for `refine_iterations` iterations after its first solution (as our
    RRT* does), then stops; RRTConnect stops at its first solution. Range = our steering step,
    goal bias = ours (RRTstar)."""
    s, w = prep.settings, prep.w
    space = _space(prep)
    si = ob.SpaceInformation(space)
    states = StateChecker(prep.checker, w)
    si.setStateValidityChecker(states)
    validator = EdgeValidator(si, prep.checker, w, s.edge_resolution)
    si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(_state(si, space, start * w))
    goal = ob.GoalStates(si)
    for g in prep.goals:
        goal.addState(_state(si, space, g * w))
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    if planner == "RRTstar":
        p: og.RRTstar | og.RRTConnect = og.RRTstar(si)
        p.setGoalBias(s.goal_bias)
    else:
        p = og.RRTConnect(si)
    p.setRange(s.step)
    p.setProblemDefinition(pdef)
    p.setup()
    t0 = time.perf_counter()
    deadline = t0 + budget
    first = {"t": np.inf, "it": -1}

    def done() -> bool:
        now = time.perf_counter()
        if now >= deadline:
            return True
        if planner == "RRTConnect":  # it stops by itself at its first solution
            return False
        if not np.isfinite(p.bestCost().value()):  # RRTstar posts its path only when it stops
            return False
        it = p.numIterations()
        if first["it"] < 0:
            first["t"], first["it"] = now - t0, it
        return it - first["it"] >= refine_iterations

    p.solve(ob.PlannerTerminationCondition(done))
    seconds = time.perf_counter() - t0
    iterations = p.numIterations() if planner == "RRTstar" else -1
    if not pdef.hasExactSolution():
        return OmplResult(
            False,
            None,
            np.inf,
            seconds,
            np.inf,
            iterations,
            validator.calls,
            validator.seconds,
            states.calls,
        )
    sol = pdef.getSolutionPath()
    path = np.asarray([_values(sol.getState(i)) for i in range(sol.getStateCount())]) / w
    if not np.isfinite(first["t"]):
        first["t"] = seconds
    return OmplResult(
        True,
        path,
        path_cost(path, w),
        seconds,
        float(first["t"]),
        iterations,
        validator.calls,
        validator.seconds,
        states.calls,
    )


def path_passes(prep: Prepared, path: Array) -> bool:
    """Whether every edge of `path` (K, 9) is feasible for the needs the motion margin protects
    (the checker's needs less the margin) at evenly spaced configurations, no farther apart
    than our resolution nor than (margin - 1 mm) 2 / sqrt(3) of backbone motion: a dense check
    independent of the clearance certificate the planners' edge checks use."""
    chk, a, b = prep.checker, path[:-1], path[1:]
    n = even_samples(chk, a, b, prep.w, prep.settings.edge_resolution)
    pts = np.concatenate(
        [a[e] + np.linspace(0.0, 1.0, int(k))[:, None] * (b[e] - a[e]) for e, k in enumerate(n)]
    )
    return bool(chk.feasible(pts, margin=False).all())


def callback_overhead(prep: Prepared, n: int = 20000) -> dict[str, float]:
    """Seconds per state check when OMPL's own C++ loop (`probabilityOfValidState`, n uniform
    states in the problem's bounds) calls: OMPL's C++ all-valid checker ("cxx"), a trivial Python
    callable ("python_noop"), and the Python state checker `plan_ompl` gives OMPL, which converts
    the state and calls our checker on that one configuration ("python_checker")."""
    out: dict[str, float] = {}

    def noop(st: ob.State) -> bool:
        return True

    for name in ("cxx", "python_noop", "python_checker"):
        si = ob.SpaceInformation(_space(prep))
        if name == "cxx":
            si.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
        elif name == "python_noop":
            si.setStateValidityChecker(noop)
        else:
            si.setStateValidityChecker(StateChecker(prep.checker, prep.w))
        si.setup()
        si.probabilityOfValidState(100)
        t0 = time.perf_counter()
        si.probabilityOfValidState(n)
        out[name] = (time.perf_counter() - t0) / n
    return out
