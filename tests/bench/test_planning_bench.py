"""The planning benchmark's measurement code on a tiny problem (seconds), so it cannot rot:
throughput is positive, the OMPL adapter finds a path our checker accepts, and the report
sections format."""

import numpy as np
import pytest

pytest.importorskip("ompl")

from bench.planning_bench import ompl_section, planning_section
from bench.planning_measure import edge_cost, solve_problem, throughput
from bench.planning_ompl import callback_overhead, path_passes, plan_ompl
from bench.planning_problems import Problem, goal_radius, home, prepare
from hyreach import DEFAULT_ARM
from hyreach.approach import approach_candidates
from hyreach.scene.schema import Box, GoalObject, Sphere
from sim_backend.ground_truth_grid import voxelise


@pytest.fixture(scope="module")
def easy() -> Problem:
    """An apple on a bare table, in front of the arm."""
    table = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
    apple = Sphere(name="apple", position=(0.75, 0.0, 0.035), radius=0.035)
    grid = voxelise([table, apple])
    goal = GoalObject(name="apple", category="apple", colour="red", shape=apple)
    cands = approach_candidates(
        grid, np.asarray(apple.position), goal_radius(goal), towards=np.array([0.3, 0.0, 0.5])
    )
    assert cands
    return Problem("easy", 0, "apple", grid, cands)


def test_throughput_is_positive(easy):
    for mode in ("tube", "points"):
        for batch in (1, 100):
            r = throughput(easy.grid, DEFAULT_ARM, mode, batch, 200, repeats=1)
            assert r.wall_rate > 0 and r.cpu_rate > 0
            assert 0.0 <= r.feasible_fraction <= 1.0


def test_certified_edges_agree_with_even_spacing_at_a_fraction_of_the_checks(easy):
    r = edge_cost(easy.grid, DEFAULT_ARM, 120, seed=1)
    assert r.n_edges > 50 and 0.0 < r.feasible < 1.0
    assert r.disagree <= 0.02 * r.n_edges  # different configurations, same verdict nearly always
    assert r.certified_feasible < r.even_feasible / 2


def test_ompl_adapter_finds_a_path_our_checker_accepts(easy):
    prep = prepare(easy, DEFAULT_ARM)
    assert prep.goals.ndim == 2 and prep.goals.shape[1] == 9
    for planner in ("RRTConnect", "RRTstar"):
        r = plan_ompl(prep, home(), planner, budget=3.0, refine_iterations=5)
        assert r.solved, planner
        assert r.path is not None
        np.testing.assert_allclose(r.path[0], home(), atol=1e-9)
        assert np.abs(prep.goals - r.path[-1]).max(axis=1).min() < 1e-6
        assert path_passes(prep, r.path)
        assert r.cost > 0 and r.edge_calls > 0 and r.seconds > 0
    over = callback_overhead(prep, n=200)
    assert all(v > 0 for v in over.values())


def test_solve_problem_and_sections_format(easy):
    rec = solve_problem(easy, DEFAULT_ARM, planners=("RRTstar", "RRTConnect"))
    assert rec.has_goal and rec.path_exists
    assert rec.runs["ours"].solved and rec.runs["ours"].passes
    assert rec.runs["RRTConnect"].solved and rec.runs["RRTConnect"].passes
    assert rec.runs["ours"].cost <= rec.runs["ours"].raw_cost + 1e-9
    records = {"easy": [rec]}
    text = "\n".join(planning_section(records, 1))
    assert "| easy |" in text
    over = {"cxx": 1e-7, "python_noop": 1e-6, "python_checker": 1e-5, "batched_rate": 1e6}
    text = "\n".join(ompl_section(records, over))
    assert "| easy | RRTConnect |" in text
