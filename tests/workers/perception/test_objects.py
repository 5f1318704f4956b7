"""Object proposals from the cloud alone (`workers.perception.objects`): a synthetic table with
a wall behind it and objects of several shapes and colours on it and on a shelf."""

from __future__ import annotations

import numpy as np
import pytest

from workers.perception.cloud import PointCloud
from workers.perception.objects import colour_name, propose_objects, supports

SPACING = 0.004  # m between synthetic surface points


def _plane(x: tuple[float, float], y: tuple[float, float], z: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(*x, SPACING), np.arange(*y, SPACING))
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)], 1)


def _wall(x: float, y: tuple[float, float], z: tuple[float, float]) -> np.ndarray:
    ys, zs = np.meshgrid(np.arange(*y, SPACING), np.arange(*z, SPACING))
    return np.stack([np.full(ys.size, x), ys.ravel(), zs.ravel()], 1)


def _sphere(c: np.ndarray, r: float, g: np.random.Generator) -> np.ndarray:
    d = g.normal(size=(int(4 * np.pi * r * r / SPACING**2), 3))
    return c + r * d / np.linalg.norm(d, axis=1, keepdims=True)


def _box(c: np.ndarray, size: tuple[float, float, float], g: np.random.Generator) -> np.ndarray:
    n = int(2 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2]) / SPACING**2)
    p = g.uniform(-0.5, 0.5, (n, 3))
    axis = g.integers(0, 3, n)
    p[np.arange(n), axis] = np.sign(p[np.arange(n), axis]) * 0.5  # onto a face
    return c + p * np.asarray(size)


def _cylinder(c: np.ndarray, r: float, h: float, g: np.random.Generator) -> np.ndarray:
    n_side = int(2 * np.pi * r * h / SPACING**2)
    a = g.uniform(0, 2 * np.pi, n_side)
    side = np.stack([r * np.cos(a), r * np.sin(a), g.uniform(-h / 2, h / 2, n_side)], 1)
    n_top = int(np.pi * r * r / SPACING**2)
    rr, b = r * np.sqrt(g.random(n_top)), g.uniform(0, 2 * np.pi, n_top)
    top = np.stack([rr * np.cos(b), rr * np.sin(b), np.full(n_top, h / 2)], 1)
    return c + np.concatenate([side, top])


# name: (points maker, colour rgb, shape class, centre)
OBJECTS = {
    "red ball": (lambda g: _sphere(np.array([0.7, -0.15, 0.035]), 0.035, g), (200, 30, 30)),
    "white box": (lambda g: _box(np.array([0.75, 0.1, 0.03]), (0.08, 0.06, 0.06), g), (230,) * 3),
    "blue can": (lambda g: _cylinder(np.array([0.85, -0.05, 0.06]), 0.03, 0.12, g), (30, 60, 200)),
    # on the shelf (a 30 x 30 cm board at z = 0.15)
    "brown cube": (lambda g: _box(np.array([0.9, 0.2, 0.175]), (0.05,) * 3, g), (110, 60, 25)),
}
TRUTH = {
    "red ball": ("sphere", "red", (0.7, -0.15, 0.035)),
    "white box": ("box", "white", (0.75, 0.1, 0.03)),
    "blue can": ("cylinder", "blue", (0.85, -0.05, 0.06)),
    "brown cube": ("box", "brown", (0.9, 0.2, 0.175)),
}


@pytest.fixture(scope="module")
def scene() -> PointCloud:
    g = np.random.default_rng(0)
    parts = [
        (_plane((0.5, 1.1), (-0.3, 0.3), 0.0), (150, 110, 70)),  # a wooden table
        (_wall(1.1, (-0.3, 0.3), (0.0, 0.5)), (220, 215, 200)),  # a pale wall behind it
        (_plane((0.8, 1.05), (0.08, 0.3), 0.15), (90, 90, 140)),  # a shelf's top
    ]
    parts += [(make(g), rgb) for make, rgb in OBJECTS.values()]
    pts = np.concatenate([p for p, _ in parts])
    cols = np.concatenate([np.tile(np.array(rgb, np.uint8), (len(p), 1)) for p, rgb in parts])
    pts = pts + g.normal(0, 0.001, pts.shape)  # a millimetre of stereo noise
    return PointCloud(pts, cols, np.ones(len(pts), np.float32))


def test_the_table_and_the_shelf_are_supports_the_wall_is_not(scene: PointCloud) -> None:
    levels = supports(scene.points)
    assert len(levels) == 2, levels
    assert abs(levels[0]) <= 0.005 and abs(levels[1] - 0.15) <= 0.005


def test_every_object_is_proposed_once_with_its_shape_colour_and_place(scene: PointCloud) -> None:
    found = propose_objects(scene)
    assert len(found) == len(TRUTH), [(o.colour, o.shape, o.centre.round(2)) for o in found]
    for name, (shape, colour, centre) in TRUTH.items():
        o = min(found, key=lambda o: float(np.linalg.norm(o.centre - np.asarray(centre))))
        assert np.linalg.norm(o.centre - np.asarray(centre)) <= 0.01, (name, o.centre)
        assert (o.shape, o.colour) == (shape, colour), name
    cube = min(found, key=lambda o: abs(o.support - 0.15))
    assert abs(cube.support - 0.15) <= 0.005 and abs(cube.size[2] - 0.05) <= 0.006


def test_two_touching_objects_of_different_colours_are_two() -> None:
    g = np.random.default_rng(1)
    table = _plane((0.5, 1.0), (-0.25, 0.25), 0.0)
    a = _sphere(np.array([0.7, 0.0, 0.03]), 0.03, g)
    b = _sphere(np.array([0.7, 0.06, 0.03]), 0.03, g)  # touching a
    pts = np.concatenate([table, a, b])
    cols = np.concatenate(
        [
            np.tile(np.array([150, 110, 70], np.uint8), (len(table), 1)),
            np.tile(np.array([200, 30, 30], np.uint8), (len(a), 1)),
            np.tile(np.array([240, 200, 30], np.uint8), (len(b), 1)),
        ]
    )
    found = propose_objects(PointCloud(pts, cols, np.ones(len(pts), np.float32)))
    assert sorted(o.colour for o in found) == ["red", "yellow"]


@pytest.mark.parametrize(
    ("rgb", "name"),
    [
        ((220, 30, 30), "red"),
        ((240, 130, 20), "orange"),
        ((120, 65, 25), "brown"),
        ((230, 220, 40), "yellow"),
        ((40, 180, 60), "green"),
        ((40, 70, 210), "blue"),
        ((130, 40, 190), "purple"),
        ((230, 90, 170), "pink"),
        ((245, 245, 245), "white"),
        ((100, 100, 100), "grey"),
        ((20, 20, 22), "black"),
    ],
)
def test_colours_are_named_by_the_hue_circle_and_achromatic_rules(rgb, name) -> None:
    assert colour_name(np.array(rgb)) == name


def test_a_shaded_white_is_white_relative_to_the_scenes_light() -> None:
    assert colour_name(np.array([110, 110, 110])) == "grey"
    assert colour_name(np.array([110, 110, 110]), gain=1.6) == "white"
