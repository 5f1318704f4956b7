"""Signed distances to primitives."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.primitive_sdf import bounding_box, signed_distance
from hyreach.scene.schema import Box, Capsule, Cylinder, Sphere

angles = st.floats(-np.pi, np.pi)


def _prims(r, p, y):
    rpy = (r, p, y)
    return [
        Box(name="b", position=(0.1, 0.2, 0.3), rpy=rpy, size=(0.2, 0.1, 0.05)),
        Cylinder(name="c", position=(0.1, 0.2, 0.3), rpy=rpy, radius=0.04, length=0.2),
        Sphere(name="s", position=(0.1, 0.2, 0.3), rpy=rpy, radius=0.05),
        Capsule(name="k", position=(0.1, 0.2, 0.3), rpy=rpy, radius=0.03, length=0.15),
    ]


@settings(max_examples=25)
@given(angles, angles, angles)
def test_inside_points_are_in_the_bounding_box(r, p, y):
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.2, 0.2, (4000, 3)) + np.array([0.1, 0.2, 0.3])
    for prim in _prims(r, p, y):
        d = signed_distance(prim, pts)
        lo, hi = bounding_box(prim)
        inside = pts[d < 0]
        assert len(inside) > 0
        assert np.all(inside >= lo - 1e-9) and np.all(inside <= hi + 1e-9)


def test_known_distances():
    box = Box(name="b", position=(0, 0, 0), size=(0.2, 0.2, 0.2))
    np.testing.assert_allclose(
        signed_distance(box, np.array([[0.3, 0, 0], [0, 0, 0]])), [0.2, -0.1]
    )
    cap = Capsule(name="k", position=(0, 0, 0), radius=0.05, length=0.2)
    np.testing.assert_allclose(
        signed_distance(cap, np.array([[0, 0, 0.25], [0.1, 0, 0]])), [0.1, 0.05]
    )
    cyl = Cylinder(name="c", position=(0, 0, 0), rpy=(np.pi / 2, 0, 0), radius=0.05, length=0.2)
    # rolled about x: its axis is now world y
    np.testing.assert_allclose(signed_distance(cyl, np.array([[0, 0.15, 0]])), [0.05], atol=1e-12)
