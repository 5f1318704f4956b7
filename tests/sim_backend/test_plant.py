"""The procedural plant: determinism, structure, names, and staying above the table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.scene.schema import Box, Capsule, Cylinder, Fruit, PlantSpec, Sphere
from sim_backend.plant import aabb, grow_plant, lowest_z, matrix_to_rpy, moved, rpy_to_matrix

FRUITS = (
    Fruit(name="red apple", category="apple", colour="red", color=(0.8, 0.1, 0.1), radius=0.032,
          phrases=("apple", "the red fruit")),
    Fruit(name="orange", category="orange", colour="orange", color=(0.95, 0.5, 0.05)),
    Fruit(name="green pear", category="pear", colour="green", color=(0.5, 0.7, 0.2)),
)  # fmt: skip
SPEC = PlantSpec(base=(0.8, 0.0, 0.06), height=0.32, n_branches=7, leaves_per_branch=5,
                 fruits=FRUITS)  # fmt: skip


def test_deterministic_per_seed() -> None:
    assert grow_plant(SPEC, 4) == grow_plant(SPEC, 4)
    parts_a, goals_a = grow_plant(SPEC, 4)
    parts_b, goals_b = grow_plant(SPEC, 5)
    assert parts_a != parts_b
    assert [g.shape.position for g in goals_a] != [g.shape.position for g in goals_b]


def test_structure_and_names() -> None:
    parts, _ = grow_plant(SPEC, 0)
    names = [p.name for p in parts]
    assert len(names) == len(set(names))
    stems = [p for p in parts if p.name.startswith("plant/stem_")]
    branches = [p for p in parts if p.name.startswith("plant/branch_")]
    leaves = [p for p in parts if p.name.startswith("plant/leaf_")]
    stalks = [p for p in parts if p.name.startswith("plant/stalk_")]
    assert len(stems) == 4 and all(isinstance(p, Capsule) for p in stems)
    assert len(branches) == 2 * 7 and all(isinstance(p, Capsule) for p in branches)
    assert len(leaves) == 7 * 5 and "plant/leaf_3_2" in names
    assert len(stalks) == len(FRUITS)
    assert len(parts) == len(stems) + len(branches) + len(leaves) + len(stalks)
    for leaf in leaves:
        assert isinstance(leaf, Box)
        assert leaf.size[2] == pytest.approx(0.003)
        assert leaf.material.texture == "leaf"
    assert all(p.material.texture == "bark" for p in stems + branches)
    yaws = np.array([leaf.rpy[2] for leaf in leaves])
    pitches = np.array([leaf.rpy[1] for leaf in leaves])
    assert np.std(np.unwrap(yaws)) > 0.3 and np.std(pitches) > 0.1


def test_fruits_are_goal_objects() -> None:
    _, goals = grow_plant(SPEC, 0)
    assert [g.name for g in goals] == [f.name for f in FRUITS]
    for goal, fruit in zip(goals, FRUITS, strict=True):
        assert isinstance(goal.shape, Sphere)
        assert goal.shape.name == fruit.name
        assert goal.shape.radius == fruit.radius
        assert goal.shape.material.texture == "fruit"
        assert goal.shape.material.color == fruit.color
        assert (goal.category, goal.colour, goal.phrases) == (
            fruit.category, fruit.colour, fruit.phrases,
        )  # fmt: skip


@pytest.mark.parametrize("seed", range(12))
def test_fruits_hang_among_leaves_and_apart(seed: int) -> None:
    parts, goals = grow_plant(SPEC, seed)
    base = np.array(SPEC.base)
    leaves = np.array([p.position for p in parts if p.name.startswith("plant/leaf_")])
    for i, g in enumerate(goals):
        c = np.array(g.shape.position)
        assert np.min(np.linalg.norm(leaves - c, axis=1)) < SPEC.leaf_length
        assert base[2] < c[2] < base[2] + SPEC.height
        assert math.hypot(*(c - base)[:2]) < 0.5 * SPEC.height
        for h in goals[i + 1 :]:
            gap = np.linalg.norm(c - np.array(h.shape.position)) - g.shape.radius - h.shape.radius
            assert gap > 0.0


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    base_z=st.floats(0.0, 0.2),
    height=st.floats(0.1, 0.8),
    n_branches=st.integers(1, 12),
    leaves=st.integers(0, 8),
    leaf_length=st.floats(0.02, 0.15),
)
def test_above_table_and_within_reach_of_base(
    seed: int, base_z: float, height: float, n_branches: int, leaves: int, leaf_length: float
) -> None:
    spec = PlantSpec(base=(0.7, -0.1, base_z), height=height, n_branches=n_branches,
                     leaves_per_branch=leaves, leaf_length=leaf_length, leaf_width=leaf_length / 2,
                     fruits=FRUITS)  # fmt: skip
    parts, goals = grow_plant(spec, seed)
    base = np.array(spec.base)
    for prim in [*parts, *(g.shape for g in goals)]:
        assert lowest_z(prim) >= -1e-9, prim.name
        lo, hi = aabb(prim)
        reach = 1.15 * height + 1.2 * leaf_length + 0.06
        assert np.all(hi - base <= reach) and np.all(base - lo <= reach), prim.name


def test_aabb_of_rotated_primitives() -> None:
    box = Box(name="b", position=(0.0, 0.0, 1.0), rpy=(0.0, math.pi / 2, 0.0), size=(0.4, 0.2, 0.1))
    lo, hi = aabb(box)
    assert np.allclose(hi - lo, [0.1, 0.2, 0.4])
    lying = Cylinder(name="c", position=(0.0, 0.0, 0.5), rpy=(math.pi / 2, 0.0, 0.0),
                     radius=0.1, length=0.6)  # fmt: skip
    assert np.allclose(aabb(lying)[1] - aabb(lying)[0], [0.2, 0.6, 0.2])
    upright = Capsule(name="k", position=(0.0, 0.0, 0.5), radius=0.1, length=0.6)
    assert lowest_z(upright) == pytest.approx(0.5 - 0.3 - 0.1)
    assert lowest_z(Sphere(name="s", position=(0, 0, 0.2), radius=0.05)) == pytest.approx(0.15)


def test_rpy_round_trip_and_moved() -> None:
    rpy = (0.3, -0.4, 2.0)
    assert np.allclose(matrix_to_rpy(rpy_to_matrix(rpy)), rpy)
    box = Box(name="b", position=(0.1, 0.2, 0.3), rpy=(0.1, 0.2, 0.3), size=(0.1, 0.1, 0.1))
    same = moved(box, np.eye(3), np.zeros(3), np.zeros(3))
    assert same.position == box.position and same.rpy == box.rpy
    Rz = rpy_to_matrix((0.0, 0.0, math.pi / 2))
    turned = moved(box, Rz, np.array([0.0, 0.0, 0.1]), np.array([0.1, 0.0, 0.0]))
    assert np.allclose(turned.position, [-0.1, 0.0, 0.4])
    assert np.allclose(rpy_to_matrix(turned.rpy), Rz @ rpy_to_matrix(box.rpy))
