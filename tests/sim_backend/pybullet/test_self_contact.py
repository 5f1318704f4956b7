"""Self-contact in the simulator's truth tally: which pairs of the arm's own links count, and
that folding the arm onto itself is counted while the home and reach postures count none; the
planner's capsule model (`hyreach.self_collision`) agrees on each posture."""

import numpy as np
import pytest

from hyreach.arm_description import ArmDescription
from hyreach.scene.schema import Scene
from hyreach.self_collision import HOME, SelfCollision
from sim_backend.config import RigidOnlyConfig
from sim_backend.pybullet.backend import PyBulletArm

H = np.array(HOME)
MAT = {"texture": "plain", "color": [0.8, 0.1, 0.1], "texture_scale": 0.1}
# an empty world (one goal far off): only the arm's own links can touch
EMPTY = Scene.model_validate(
    {
        "schema_version": 1,
        "name": "empty",
        "home": list(HOME),
        "objects": [],
        "goals": [
            {"name": "ball", "category": "ball", "colour": "red",
             "shape": {"type": "sphere", "name": "ball", "position": [1.5, 1.5, 0.3],
                       "radius": 0.04, "material": MAT}}
        ],
    }
)  # fmt: skip
FOLD = H.copy()
FOLD[2] = 3.0  # the elbow folded shut: wrist 1 comes down onto the upper arm
REACH = H + np.array([0.0, 0.4, -0.6, 0.0, 0.0, 0.0, 50.0, 0.0, 0.0])  # forward and up, bent
REACH_SIDE = H + np.array([-0.5, 0.6, -0.9, 0.3, 0.0, 0.0, 0.0, 80.0, 0.0])
CURL = np.array([2.614, -2.676, 2.149, -2.356, -2.466, -0.356, 0.0, 0.0, 96.0])
CURL_0 = np.r_[CURL[:6], 0.0, 0.0, 0.0]  # the same joints, the segment straight
# URDF link -> the planner's capsule
PART = {"link_1": "base", "link_2": "upper arm", "link_3": "forearm", "link_4": "wrist 1",
        "link_5": "wrist 2", "link_6": "wrist 3", "mount": "mount"}  # fmt: skip


def _part(link: str) -> str:
    return "soft" if link.startswith("soft_") else PART[link]


@pytest.fixture(scope="module")
def arm():
    with PyBulletArm() as a:
        yield a


@pytest.fixture(scope="module")
def planner():
    return SelfCollision(ArmDescription())


def _planner_kinds(sc: SelfCollision, pairs) -> set[tuple[str, str]]:
    kind = lambda c: "soft" if c >= 7 else sc.names[c]  # noqa: E731
    return {(kind(a), kind(b)) for a, b in pairs}


def test_the_counted_pairs_are_the_planners_and_those_it_proves_apart(arm, planner):
    arm.reset(EMPTY, 0)
    names = arm._self_pairs.names
    assert len(names) == len(set(names)) == 14 + 12 * 5
    kinds = {tuple(_part(n) for n in name.split("-")) for name in names}
    for gone in ("link_5-link_6", "link_6-mount", "link_5-mount", "mount-soft_1",
                 "link_6-soft_3", "soft_0-soft_2", "link_2-link_3"):  # fmt: skip
        assert gone not in names
    checked = _planner_kinds(planner, planner.pairs)
    apart = _planner_kinds(planner, [p for p, why in planner.excluded.items() if why == "apart"])
    assert checked <= kinds  # every kind of pair the planner checks is counted
    assert kinds - checked <= apart  # the others can never touch, the planner finds


def test_the_rigid_only_arm_counts_its_straight_link_against_the_arm():
    with PyBulletArm(RigidOnlyConfig()) as a:
        a.reset(EMPTY, 0)
        names = a._self_pairs.names
        assert len(names) == 14 + 4 and "link_3-soft_0" in names and "link_5-soft_0" not in names
        assert a.truth.contact_tally().self_motions == 0
        a.actuate(FOLD)
        t = a.truth.contact_tally()
        assert t.self_motions == 1 and "link_2-link_4" in t.self_pairs


def test_home_and_reach_postures_count_no_self_contact(arm, planner):
    arm.reset(EMPTY, 0)
    t = arm.truth.contact_tally()
    assert t.motions == 1 and t.samples > 10  # the reset's move home was sampled
    assert (t.self_motions, t.self_samples, t.self_pairs) == (0, 0, ())
    for u in (REACH, REACH_SIDE, CURL_0, H):
        assert arm.actuate(u).settled
        assert arm.truth.contacts().self_pairs == ()
    t = arm.truth.contact_tally()
    assert t.motions == 5 and t.self_motions == 0 and t.self_pairs == ()
    assert not planner.check(np.array([H, REACH, REACH_SIDE, CURL_0])).collides.any()


def test_folding_the_elbow_shut_is_counted(arm, planner):
    arm.reset(EMPTY, 0)
    assert arm.actuate(FOLD).settled
    assert "link_2-link_4" in arm.truth.contacts().self_pairs
    snap = arm.truth.snapshot("ball")
    assert "link_2-link_4" in snap.self_now and snap.rigid_now == snap.soft_now == ()
    t = snap.tally
    assert t.self_motions == 1 and 0 < t.self_samples <= t.samples
    assert "link_2-link_4" in t.self_pairs
    assert planner.check(FOLD[None]).collides[0]
    assert "upper arm and wrist 1" in planner.describe(FOLD)
    arm.actuate(H)  # unfolding starts in contact: that motion counts too
    arm.actuate(H)
    assert arm.truth.contacts().self_pairs == ()
    assert arm.truth.contact_tally().self_motions == 2


def test_the_soft_segment_bent_onto_the_arm_is_counted(arm, planner):
    arm.reset(EMPTY, 0)
    arm.actuate(CURL_0)
    assert arm.truth.contact_tally().self_motions == 0
    assert arm.actuate(CURL).settled  # chamber 3 at 96 kPa: the tip curls onto the forearm
    now = arm.truth.contacts().self_pairs
    t = arm.truth.contact_tally()
    assert t.self_motions == 1 and set(t.self_pairs) >= set(now) and now
    assert all(p.split("-")[1].startswith("soft_") for p in t.self_pairs)
    assert {p.split("-")[0] for p in now} <= {"link_3", "link_4"}  # forearm, wrist 1
    assert planner.check(CURL[None]).collides[0]
    assert "forearm and soft segment 18-20 cm" in planner.describe(CURL)
