"""Scene instances: jitter within ranges, determinism, the plant, and the built-in layouts."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from hyreach.scene.schema import (
    Box,
    Cylinder,
    Fruit,
    GoalObject,
    Jitter,
    PlantSpec,
    Primitive,
    Randomization,
    Scene,
    Sphere,
)
from sim_backend.plant import aabb, grow_plant, lowest_z, rpy_to_matrix
from sim_backend.scenes import SceneInstance, builtin_scene_names, instantiate, load_scene

HOME_TIP = np.array([0.55, 0.0, 0.35])  # m, the soft tip at the home actuation
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)
SEEDS = range(12)


def _goal(name: str, position: tuple[float, float, float]) -> GoalObject:
    shape = Sphere(name=name, position=position, radius=0.03)
    return GoalObject(name=name, category="thing", colour="red", shape=shape)


def _scene(jitter: tuple[Jitter, ...] = (), plant: PlantSpec | None = None, reseed=True) -> Scene:
    return Scene(
        name="t",
        home=HOME,
        objects=(
            Box(name="crate", position=(0.7, 0.0, 0.1), rpy=(0.0, 0.0, 0.3), size=(0.1, 0.2, 0.2)),
            Cylinder(name="can", position=(0.7, 0.2, 0.05), radius=0.03, length=0.1),
        ),
        goals=(_goal("ball", (0.8, 0.05, 0.03)),),
        plant=plant,
        randomization=Randomization(jitter=jitter, reseed_plant=reseed),
    )


def _by_name(inst: SceneInstance) -> dict[str, Primitive]:
    return {p.name: p for p in [*inst.obstacles, *(g.shape for g in inst.goals)]}


def _yaw_of(prim: Primitive) -> float:
    R = rpy_to_matrix(prim.rpy)
    return math.atan2(R[1, 0], R[0, 0])


@pytest.mark.parametrize("name", ["open", "obstacle", "clutter", "holes"])
def test_builtins_instantiate(name: str) -> None:
    scene = load_scene(name)
    inst = instantiate(scene, 3)
    assert isinstance(inst, SceneInstance) and inst.seed == 3 and inst.scene is scene
    names = [p.name for p in inst.obstacles] + inst.goal_names
    assert len(names) == len(set(names))
    assert "table" in names and "back_wall" in names
    expected_goals = [g.name for g in scene.goals]
    if scene.plant is not None:
        expected_goals += [f.name for f in scene.plant.fruits]
        assert sum(p.name.startswith("plant/leaf_") for p in inst.obstacles) >= 30
    assert inst.goal_names == expected_goals
    assert set(inst.goal_positions()) == set(expected_goals)
    assert inst.goal(expected_goals[0]).name == expected_goals[0]
    with pytest.raises(KeyError, match="goals"):
        inst.goal("unicorn")


def test_zero_jitter_gives_the_file_exactly() -> None:
    zero = (Jitter(target="crate"), Jitter(target="ball", xyz=(0.0, 0.0, 0.0), yaw=0.0))
    for scene in (_scene(), _scene(zero)):
        for seed in (0, 1, 17):
            inst = instantiate(scene, seed)
            assert inst.obstacles == scene.objects
            assert inst.goals == scene.goals


def test_builtin_without_jitter_is_the_file() -> None:
    scene = load_scene("obstacle")
    still = scene.model_copy(update={"randomization": Randomization()})
    inst = instantiate(still, 0)
    assert inst.obstacles == scene.objects and inst.goals == scene.goals


def test_deterministic_per_seed_and_different_across_seeds() -> None:
    scene = load_scene("clutter")
    assert instantiate(scene, 5) == instantiate(scene, 5)
    a, b = instantiate(scene, 5), instantiate(scene, 6)
    assert a.goal_positions().keys() == b.goal_positions().keys()
    assert any(not np.allclose(a.goal_positions()[k], b.goal_positions()[k]) for k in a.goal_names)


@pytest.mark.parametrize("name", ["open", "obstacle", "holes"])
def test_jitter_stays_within_ranges(name: str) -> None:
    scene = load_scene(name)
    nominal = {p.name: p for p in [*scene.objects, *(g.shape for g in scene.goals)]}
    moved_any = set()
    for seed in SEEDS:
        inst = _by_name(instantiate(scene, seed))
        for j in scene.randomization.jitter:
            p0, p1 = nominal[j.target], inst[j.target]
            d = np.asarray(p1.position) - np.asarray(p0.position)
            assert np.all(np.abs(d) <= np.asarray(j.xyz) + 1e-12), (j.target, d)
            dyaw = (_yaw_of(p1) - _yaw_of(p0) + math.pi) % (2 * math.pi) - math.pi
            assert abs(dyaw) <= j.yaw + 1e-9
            if np.any(np.abs(d) > 1e-4):
                moved_any.add(j.target)
    assert moved_any == {j.target for j in scene.randomization.jitter if any(j.xyz)}


def test_yaw_turns_about_the_objects_own_vertical() -> None:
    scene = _scene((Jitter(target="crate", yaw=0.5),))
    turned = set()
    for seed in SEEDS:
        crate = _by_name(instantiate(scene, seed))["crate"]
        assert crate.position == (0.7, 0.0, 0.1)
        R0, R1 = rpy_to_matrix((0.0, 0.0, 0.3)), rpy_to_matrix(crate.rpy)
        assert np.allclose(R1[:, 2], [0.0, 0.0, 1.0])  # still upright
        turned.add(round(math.atan2((R0.T @ R1)[1, 0], (R0.T @ R1)[0, 0]), 6))
    assert len(turned) == len(SEEDS) and max(abs(t) for t in turned) <= 0.5


FRUIT = Fruit(name="plum", category="plum", colour="purple", color=(0.4, 0.1, 0.4))
PLANT = PlantSpec(base=(0.8, 0.0, 0.05), height=0.3, n_branches=5, leaves_per_branch=3,
                  fruits=(FRUIT,), seed=11)  # fmt: skip


def test_plant_seed_follows_reseed_flag() -> None:
    fixed = _scene(plant=PLANT, reseed=False)
    assert instantiate(fixed, 1).obstacles == instantiate(fixed, 2).obstacles
    parts, fruits = grow_plant(PLANT, 11)
    assert list(instantiate(fixed, 1).obstacles[2:]) == parts
    assert instantiate(fixed, 1).goals[1] == fruits[0]
    reseeded = _scene(plant=PLANT, reseed=True)
    assert instantiate(reseeded, 1).obstacles != instantiate(reseeded, 2).obstacles
    assert list(instantiate(reseeded, 4).obstacles[2:]) == grow_plant(PLANT, 4)[0]


def test_plant_jitter_moves_every_part_together() -> None:
    """One rigid motion for the whole plant: the same yaw for every part, pairwise distances
    and heights kept, the stem base shifted within the range."""
    scene = _scene((Jitter(target="plant", xyz=(0.02, 0.02, 0.0), yaw=1.0),), PLANT, reseed=False)
    parts, fruits = grow_plant(PLANT, 11)
    grown = {p.name: p for p in [*parts, *(f.shape for f in fruits)]}
    c0 = np.array([p.position for p in grown.values()])
    for seed in (0, 1, 2):
        inst = _by_name(instantiate(scene, seed))
        c1 = np.array([inst[name].position for name in grown])
        assert not np.allclose(c0, c1)
        assert np.allclose(c1[:, 2], c0[:, 2])
        d0 = np.linalg.norm(c0[:, None] - c0[None], axis=-1)
        d1 = np.linalg.norm(c1[:, None] - c1[None], axis=-1)
        assert np.allclose(d0, d1, atol=1e-9)
        turns = [
            rpy_to_matrix(inst[name].rpy) @ rpy_to_matrix(p.rpy).T for name, p in grown.items()
        ]
        assert all(np.allclose(T, turns[0], atol=1e-9) for T in turns)
        assert np.allclose(turns[0][:, 2], [0.0, 0.0, 1.0])
        shift = np.asarray(inst["plant/stem_0"].position) - np.asarray(
            grown["plant/stem_0"].position
        )
        assert np.all(np.abs(shift[:2]) <= 0.02 + 1e-3)  # stem_0 sits (nearly) on the yaw axis
        assert inst["crate"] == scene.objects[0]


def test_fruit_jitter_moves_only_that_fruit() -> None:
    scene = _scene((Jitter(target="plum", xyz=(0.01, 0.0, 0.0)),), PLANT, reseed=False)
    parts, fruits = grow_plant(PLANT, 11)
    inst = instantiate(scene, 3)
    assert list(inst.obstacles[2:]) == parts
    d = np.asarray(inst.goal("plum").shape.position) - np.asarray(fruits[0].shape.position)
    assert 0 < abs(d[0]) <= 0.01 and d[1] == 0 and d[2] == 0


def test_several_jitters_on_one_target_add_up() -> None:
    one = Jitter(target="ball", xyz=(0.01, 0.0, 0.0))
    ball = _by_name(instantiate(_scene((one, one)), 9))["ball"]
    assert abs(ball.position[0] - 0.8) <= 0.02 and ball.position[1:] == (0.05, 0.03)


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_bad_seed(seed: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        instantiate(_scene(), seed)  # type: ignore[arg-type]


# --- the built-in layouts keep their promises -------------------------------------------------


def _instances(name: str) -> Iterator[SceneInstance]:
    scene = load_scene(name)
    for seed in SEEDS:
        yield instantiate(scene, seed)


@pytest.mark.parametrize("name", ["open", "obstacle", "clutter", "holes"])
def test_layout_clear_of_the_arm_and_goals_reachable(name: str) -> None:
    for inst in _instances(name):
        for prim in inst.obstacles:
            if prim.name in ("table", "back_wall"):
                continue
            assert aabb(prim)[0][0] >= 0.55, prim.name
            assert lowest_z(prim) >= -1e-9, prim.name
        for g in inst.goals:
            c = np.asarray(g.shape.position)
            assert 0.65 <= c[0] <= 0.92 and abs(c[1]) <= 0.25 and 0.02 <= c[2] <= 0.35, g.name
            assert 0.22 <= np.linalg.norm(c - HOME_TIP) <= 0.47, g.name
            assert len(g.phrases) >= 2 and g.category and g.colour


def _world(inst: SceneInstance):  # -> (pybullet client, body id -> name)
    pb = pytest.importorskip("pybullet")
    from pybullet_utils.bullet_client import BulletClient

    client = BulletClient(connection_mode=pb.DIRECT)
    names: dict[int, str] = {}
    for prim in [*inst.obstacles, *(g.shape for g in inst.goals)]:
        if isinstance(prim, Box):
            shape = client.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in prim.size])
        elif isinstance(prim, Sphere):
            shape = client.createCollisionShape(pb.GEOM_SPHERE, radius=prim.radius)
        else:
            kind = pb.GEOM_CYLINDER if isinstance(prim, Cylinder) else pb.GEOM_CAPSULE
            shape = client.createCollisionShape(kind, radius=prim.radius, height=prim.length)
        quat = client.getQuaternionFromEuler(list(prim.rpy))
        names[client.createMultiBody(0, shape, -1, list(prim.position), quat)] = prim.name
    return client, names


def _seen_fraction(client, names: dict[int, str], eye: np.ndarray, goal: GoalObject) -> float:
    """Share of rays from `eye` to points spread over the goal that reach the goal first."""
    rng = np.random.default_rng(0)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    lo, hi = aabb(goal.shape)
    points = np.asarray(goal.shape.position) + d * 0.9 * (hi - lo) / 2
    hits = client.rayTestBatch([eye.tolist()] * len(points), points.tolist())
    return float(np.mean([names.get(h[0]) == goal.name for h in hits]))


def test_open_goals_in_plain_sight_from_home() -> None:
    for inst in _instances("open"):
        client, names = _world(inst)
        for g in inst.goals:
            first = client.rayTest(HOME_TIP.tolist(), list(g.shape.position))[0][0]
            assert names.get(first) == g.name
            assert _seen_fraction(client, names, HOME_TIP, g) > 0.25, g.name
        client.disconnect()


def test_obstacles_block_the_direct_path() -> None:
    for inst in _instances("obstacle"):
        client, names = _world(inst)
        for g in inst.goals:
            first = client.rayTest(HOME_TIP.tolist(), list(g.shape.position))[0][0]
            assert names.get(first) in {"crate", "pillar", "block"}, g.name
        client.disconnect()


def test_clutter_fruits_heavily_occluded() -> None:
    seen = []
    for inst in _instances("clutter"):
        client, names = _world(inst)
        seen += [_seen_fraction(client, names, HOME_TIP, g) for g in inst.goals]
        client.disconnect()
    assert np.mean(seen) < 0.5
    assert np.mean(np.asarray(seen) < 0.9) > 0.9


def test_holes_goals_hidden_from_home_but_seen_through_the_hole() -> None:
    # viewpoints higher up in front of the hole look down through it
    eyes = ((0.62, 0.0, 0.46), (0.6, 0.04, 0.48), (0.62, -0.05, 0.48), (0.58, 0.0, 0.5))
    beside = [np.array(p) for p in eyes]
    for inst in _instances("holes"):
        client, names = _world(inst)
        for g in inst.goals:
            assert _seen_fraction(client, names, HOME_TIP, g) == 0.0, g.name
            # (a single eye can see at most about half of a convex object)
            assert max(_seen_fraction(client, names, eye, g) for eye in beside) > 0.3, g.name
        client.disconnect()


@pytest.mark.parametrize("name", builtin_scene_names())
def test_goals_do_not_overlap_each_other(name: str) -> None:
    for inst in _instances(name):
        client, names = _world(inst)
        ids = {v: k for k, v in names.items()}
        for i, a in enumerate(inst.goal_names):
            for b in inst.goal_names[i + 1 :]:
                assert not client.getClosestPoints(ids[a], ids[b], 0.0), (a, b)
        client.disconnect()
