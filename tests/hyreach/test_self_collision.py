"""The self-collision model: its pairs, a folded arm, and the compiled kernel against a
brute-force pairwise segment distance on the numpy FK."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.backbone import rigid_polyline, soft_frames
from hyreach.self_collision import (
    HOME,
    N_RIGID_CAPSULES,
    SelfCollision,
    segment_distance,
)
from sim_backend.scenes import load_scene
from workers.planning.problem import HOME as PLANNING_HOME

SC = SelfCollision(DEFAULT_ARM)
# the wrist folded back so that the bent soft segment lies across the forearm
FOLD = np.array([2.614, -2.106, 2.339, 0.244, -2.323, 1.185, 27.905, 37.305, 96.909])
finite = st.floats(-0.5, 0.5, allow_nan=False)


def _random(n: int, seed: int) -> np.ndarray:
    """Configurations over every joint's full turn (the elbow within its limits), pressures
    over their range."""
    rng = np.random.default_rng(seed)
    u = np.empty((n, 9))
    u[:, :6] = rng.uniform(-np.pi, np.pi, (n, 6))
    u[:, 6:] = rng.uniform(0.0, 100.0, (n, 3))
    return u


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (M,) from points p (M, 3) to the segment a -> b (3,)."""
    d = b - a
    t = np.clip(((p - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def _brute(a0, a1, b0, b1, n: int = 4001) -> float:
    """Segment-segment distance by brute force: the least exact point-to-segment distance
    over n points along the first (error at most its length / (2 (n - 1)))."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    return float(_point_segment(a0 + t * (a1 - a0), b0, b1).min())


def test_home_is_one_pose_for_everyone_and_clear():
    assert tuple(HOME) == tuple(PLANNING_HOME)
    for scene in ("open", "obstacle", "clutter", "holes"):
        assert tuple(load_scene(scene).home) == tuple(HOME)
    r = SC.check(np.asarray(HOME))
    assert not r.collides[0] and r.clearance[0] > 0.05  # 71 mm: forearm / wrist 3
    assert SC.describe(np.asarray(HOME)) == ""


def test_excluded_pairs_follow_the_documented_rules():
    names = SC.names
    home = {(names[a], names[b]) for (a, b), why in SC.excluded.items() if why == "home"}
    assert home == {
        ("wrist 3", "soft segment 0-2 cm"),
        ("wrist 3", "soft segment 2-4 cm"),
        ("mount", "soft segment 2-4 cm"),
        ("mount", "soft segment 4-6 cm"),
    }
    n = len(names)
    for a in range(n - 1):
        assert SC.excluded[(a, a + 1)] == "adjacent"
    for a in range(N_RIGID_CAPSULES, n):
        for b in range(a + 2, n):
            assert SC.excluded[(a, b)] == "soft-soft"
    checked = {tuple(p) for p in SC.pairs.tolist()}
    every = {(a, b) for a in range(n) for b in range(a + 1, n)}
    assert checked | set(SC.excluded) == every and not checked & set(SC.excluded)
    # what the arm can really do to itself stays checked
    for pair in [("base", "forearm"), ("upper arm", "wrist 1"), ("forearm", "mount")]:
        assert (names.index(pair[0]), names.index(pair[1])) in checked
    for k in range(10):
        assert (names.index("forearm"), N_RIGID_CAPSULES + k) in checked


def test_home_pairs_always_touch_and_apart_pairs_never_do():
    u = _random(20_000, 1)
    P = SC.points(u)
    for (a, b), why in SC.excluded.items():
        if why not in ("home", "apart"):
            continue
        d = np.array([segment_distance(P[i], a, b) for i in range(0, len(u), 20)])
        c = d - SC.radii[a] - SC.radii[b]
        if why == "home":
            assert c.max() < 0, (SC.names[a], SC.names[b])
        else:
            assert c.min() > 0, (SC.names[a], SC.names[b])


@settings(max_examples=30, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi))
def test_a_wrist_folded_onto_the_forearm_is_flagged(q1, q2, q3):
    """The forearm-to-soft geometry depends only on the wrist joints and the pressures: the
    fold collides whatever the shoulder and elbow do, and the soft segment against the forearm
    is the closest pair."""
    u = FOLD.copy()
    u[:3] = q1, q2, q3
    r = SC.check(u)
    assert r.collides[0]
    forearm = SC.names.index("forearm")
    soft = [k for k, (a, b) in enumerate(SC.pairs) if a == forearm and b >= N_RIGID_CAPSULES]
    c = SC.clearances(u)[0]
    np.testing.assert_allclose(c[soft], SC.clearances(FOLD)[0][soft], atol=1e-9)
    assert c[soft].min() < -0.05
    assert "forearm and soft segment" in SC.describe(u)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_kernel_matches_a_brute_force_pairwise_reference(seed):
    """Least clearance and verdict of the compiled check on numpy FK (`rigid_polyline`,
    `soft_frames`) and brute-force segment distances over every checked pair."""
    u = _random(3, seed)
    s = np.linspace(0.0, DEFAULT_ARM.soft.length, SC.n_soft + 1)[1:]
    P = np.concatenate(
        [rigid_polyline(u, DEFAULT_ARM), soft_frames(u, DEFAULT_ARM, s)[:, :, :3, 3]], axis=1
    )
    np.testing.assert_allclose(SC.points(u), P, atol=1e-12)
    r = SC.check(u)
    fast = SC.check(u, exact=False)
    for i in range(len(u)):
        ref = min(
            _brute(P[i, a], P[i, a + 1], P[i, b], P[i, b + 1]) - SC.radii[a] - SC.radii[b]
            for a, b in SC.pairs
        )
        assert r.clearance[i] == pytest.approx(ref, abs=2e-4)
        if abs(ref) > 2e-4:
            assert r.collides[i] == (ref < 0) == fast.collides[i]


@settings(max_examples=300, deadline=None)
@given(st.lists(finite, min_size=12, max_size=12), st.integers(0, 3))
def test_segment_distance_is_exact(coords, degenerate):
    """Against brute force, including points (zero-length segments) and parallel segments."""
    p = np.asarray(coords).reshape(4, 3)
    if degenerate == 1:
        p[1] = p[0]
    elif degenerate == 2:
        p[3] = p[2] + (p[1] - p[0]) * 0.7  # parallel
    elif degenerate == 3:
        p[1], p[3] = p[0], p[2]
    ref = min(_brute(p[0], p[1], p[2], p[3]), _brute(p[2], p[3], p[0], p[1]))
    assert segment_distance(p, 0, 2) == pytest.approx(ref, abs=5e-4)
    assert segment_distance(p, 0, 2) <= ref + 1e-12


def test_bad_configurations_are_refused():
    with pytest.raises(ValueError, match="shape"):
        SC.check(np.zeros((2, 8)))
    with pytest.raises(ValueError, match="finite"):
        SC.check(np.full(9, np.nan))
