"""Edge checking: the clearance certificate (conservative advancement) against dense sampling,
and the evenly spaced fallback against checking every sample."""

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM, LimitError
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.planning.checker import FeasibilityChecker
from workers.planning.edges import edges_feasible
from workers.planning.planner import MOTION_MARGIN
from workers.planning.problem import HOME

W = np.r_[np.ones(6), np.full(3, 0.01)]  # the planner's metric: rad, and kPa / 100


def _edges(n, seed, spread=0.25):
    rng = np.random.default_rng(seed)
    a = np.asarray(HOME) + np.c_[rng.uniform(-0.8, 0.8, (n, 6)), np.zeros((n, 3))]
    a[:, 6:] = rng.uniform(0, 100, (n, 3))
    b = a + np.c_[rng.normal(0, spread, (n, 6)), rng.normal(0, 30, (n, 3))]
    b[:, 6:] = np.clip(b[:, 6:], 0, 100)
    return a, b


def _dense_ok(checker, a, b, n=300):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(checker.feasible(a + t * (b - a)).all())


@pytest.mark.parametrize(
    "options", [{}, {"rigid_only": True}, {"mode": "tip"}, {"tau": 0}], ids=str
)
@pytest.mark.parametrize("scene", ["clutter", "holes"])
def test_certified_edges_hold_between_their_samples(scene_grids, scene, options):
    """Every edge the margin checker certifies is feasible all along it for the checker without
    the margin (checked at 300 configurations), and the certificate looks at far fewer
    configurations than even spacing at the margin's step would."""
    _, grid = scene_grids[scene]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=MOTION_MARGIN, **options)
    plain = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=0.0, **options)
    a, b = _edges(300, 3)
    ok, checked = checker.edges(a, b, np.full(len(a), 2))
    assert 0.2 < ok.mean() < 0.95  # the sample has both kinds
    for i in np.flatnonzero(ok)[:120]:
        assert _dense_ok(plain, a[i], b[i]), f"edge {i} certified but infeasible in between"
    bound = np.abs(b - a) @ checker.displacement_per_unit
    even = np.ceil(bound / (2 * (MOTION_MARGIN - 0.001) / np.sqrt(3))) + 1
    assert np.median(checked[ok]) < 0.5 * np.median(even[ok])


def test_an_edge_through_an_obstacle_fails_with_few_checks(scene_grids):
    """An edge whose middle is infeasible fails, and the walk stops at the first infeasible
    configuration rather than checking the whole edge."""
    _, grid = scene_grids["clutter"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=MOTION_MARGIN)
    a, b = _edges(2000, 5, spread=0.6)
    ok_a, ok_b = checker.feasible(a), checker.feasible(b)
    mid_bad = ~checker.feasible((a + b) / 2)
    pick = np.flatnonzero(ok_a & ok_b & mid_bad)
    assert len(pick) > 10
    ok, checked = checker.edges(a[pick], b[pick], np.full(len(pick), 2))
    assert not ok.any()
    bound = np.abs(b[pick] - a[pick]) @ checker.displacement_per_unit
    even = np.ceil(bound / (2 * (MOTION_MARGIN - 0.001) / np.sqrt(3))) + 1
    assert np.median(checked) < np.median(even) / 2


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 40))
def test_evenly_spaced_edges_match_checking_every_sample(seed, n):
    """Without a margin (and in "points" mode) an edge is its n evenly spaced configurations:
    the bisection order with early exit gives the verdict of checking all of them."""
    grid = _clutter_grid()
    for mode, margin in (("tube", 0.0), ("points", MOTION_MARGIN)):
        checker = FeasibilityChecker(grid, DEFAULT_ARM, mode=mode, motion_margin=margin)
        a, b = _edges(40, seed, spread=0.4)
        ok, checked = checker.edges(a, b, np.full(len(a), n))
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        every = checker.feasible((a[:, None] + t * (b - a)[:, None]).reshape(-1, 9))
        np.testing.assert_array_equal(ok, every.reshape(len(a), n).all(axis=1))
        assert (checked[ok] == n).all() and (checked <= n).all()


@cache
def _clutter_grid():
    return ground_truth_grid(instantiate(load_scene("clutter"), 0))


def test_edges_feasible_refuses_bad_edges(scene_grids):
    _, grid = scene_grids["open"]
    checker = FeasibilityChecker(grid, DEFAULT_ARM, motion_margin=MOTION_MARGIN)
    a = np.asarray(HOME, float)
    with pytest.raises(LimitError, match="finite"):
        edges_feasible(checker, a, np.full(9, np.nan), W, 0.02)
    with pytest.raises(LimitError, match="shape"):
        checker.edges(a[None], np.zeros((2, 9)), np.array([2, 2]))
