"""The procedural scene generator: a pure function of its seed, split by seed range, objects of
every colour family and of more than 25 categories resting on the table or a support without
touching each other, distractors of the goal's colour and of its category, leafy plants bearing
fruits in some scenes, scene files that load back and into the simulator."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hyreach.scene.schema import Box, Capsule, Cylinder, Sphere
from sim_backend.scenes import instantiate, load_scene
from sim_backend.scenes.generator import (
    COLOURS,
    FRUIT_KINDS,
    KINDS,
    PLANT_FOOTPRINT,
    REGION_X,
    REGION_Y,
    SPLITS,
    generate,
    main,
    split_of,
    split_seeds,
    to_yaml,
)

TEST_SEEDS = split_seeds("test", 120)


def test_a_scene_is_a_function_of_its_seed_and_its_split_is_its_range():
    assert generate(20007) == generate(20007) != generate(20008)
    assert [split_of(s) for s in (0, 9_999, 10_000, 19_999, 20_000, 29_999)] == [
        "train", "train", "dev", "dev", "test", "test",
    ]  # fmt: skip
    ranges = sorted(SPLITS.values())
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(ranges))  # disjoint
    with pytest.raises(ValueError, match="seeds lie in"):
        generate(30_000)
    with pytest.raises(ValueError, match="split must be"):
        split_seeds("validation", 3)
    assert split_seeds("dev", 2) == [10_000, 10_001]


def _bottom_and_footprint(shape) -> tuple[float, float, float, float]:
    """(bottom z, footprint radius, x, y) of a generated primitive (m)."""
    x, y, z = shape.position
    if isinstance(shape, Sphere):
        return z - shape.radius, shape.radius, x, y
    if isinstance(shape, Box):
        return z - shape.size[2] / 2, 0.5 * float(np.hypot(*shape.size[:2])), x, y
    if isinstance(shape, Cylinder):
        return z - shape.length / 2, shape.radius, x, y
    assert isinstance(shape, Capsule)  # lying on its side
    return z - shape.radius, shape.length / 2 + shape.radius, x, y


@pytest.mark.parametrize("seed", TEST_SEEDS[:40])
def test_objects_rest_on_a_surface_apart_from_each_other_in_reach(seed):
    scene = generate(seed)
    tops = [0.0] + [
        o.position[2] + o.size[2] / 2 for o in scene.objects if o.name.startswith("support_")
    ]
    placed = []
    assert 3 <= len(scene.goals) <= 6
    for g in scene.goals:
        bottom, r, x, y = _bottom_and_footprint(g.shape)
        assert min(abs(bottom - t) for t in tops) < 1e-3, (g.name, bottom, tops)
        assert (
            REGION_X[0] - 0.1 <= x <= REGION_X[1] + 0.1
            and REGION_Y[0] - 0.1 <= y <= REGION_Y[1] + 0.1
        )
        assert (
            g.category in KINDS
            and g.colour in COLOURS
            and g.name.startswith(f"{g.colour} {g.category}")
        )
        placed.append((x, y, r))
    for (x1, y1, r1), (x2, y2, r2) in itertools.combinations(placed, 2):
        assert np.hypot(x1 - x2, y1 - y2) >= r1 + r2


def test_the_test_split_covers_the_categories_and_every_colour_family():
    scenes = [generate(s) for s in TEST_SEEDS]
    categories = {g.category for s in scenes for g in s.goals}
    colours = {g.colour for s in scenes for g in s.goals}
    assert len(KINDS) >= 25 and len(categories) >= 25
    assert colours == set(COLOURS)  # white, grey and black included
    # distractors: the goal's colour on another category, and its category in another colour
    same_colour = same_category = 0
    for s in scenes:
        goal, rest = s.goals[0], s.goals[1:]
        same_colour += any(g.colour == goal.colour and g.category != goal.category for g in rest)
        same_category += any(g.category == goal.category and g.colour != goal.colour for g in rest)
    assert same_colour >= 30 and same_category >= 20


def test_some_scenes_grow_a_plant_whose_fruits_are_goals_clear_of_the_other_objects():
    planted = [(s, generate(s)) for s in TEST_SEEDS if generate(s).plant is not None]
    assert 0.15 * len(TEST_SEEDS) <= len(planted) <= 0.45 * len(TEST_SEEDS)
    for seed, scene in planted:
        assert scene.plant is not None
        base = np.asarray(scene.plant.base[:2])
        assert 1 <= len(scene.plant.fruits) <= 2
        assert all(f.category in FRUIT_KINDS and f.colour in COLOURS for f in scene.plant.fruits)
        for g in scene.goals:  # nothing stands in the plant
            assert np.linalg.norm(np.asarray(g.shape.position[:2]) - base) >= PLANT_FOOTPRINT
        names = {g.name for g in instantiate(scene, seed).goals}
        assert {f.name for f in scene.plant.fruits} <= names


def test_a_scene_file_loads_back_and_into_the_simulator(tmp_path):
    from sim_backend.pybullet.backend import PyBulletArm

    path = tmp_path / "gen.yaml"
    assert main(["--seed", "20003", "--out", str(path)]) == 0
    assert load_scene(path) == generate(20003)
    assert to_yaml(generate(20003)) == path.read_text()
    with PyBulletArm() as arm:
        arm.reset(path, 0)
        truth = arm.truth.goal_positions()
    for g in generate(20003).goals:
        assert np.linalg.norm(truth[g.name] - np.asarray(g.shape.position)) < 0.01  # settled


def test_a_bad_seed_is_a_one_line_error(capsys):
    assert main(["--seed", "-1"]) == 2
    assert "seeds lie in 0..29999" in capsys.readouterr().err
