"""Approach candidates: geometry of every candidate (property), and the carve margin that lets
an object whose estimated radius is short of its reconstructed surface still be approached."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.approach import CARVE_MARGIN, approach_candidates, clear_lengths
from hyreach.scene.schema import Box, Sphere
from sim_backend.ground_truth_grid import voxelise

TABLE = Box(name="table", position=(0.45, 0.0, -0.02), size=(1.5, 1.2, 0.04))
APPLE = Sphere(name="apple", position=(0.7, 0.0, 0.2), radius=0.035)
LEAF = Box(name="leaf", position=(0.64, 0.0, 0.2), size=(0.005, 0.12, 0.12))
GRID = voxelise([TABLE, APPLE, LEAF])


@settings(max_examples=25, deadline=None)
@given(
    dx=st.floats(-0.02, 0.02),
    dz=st.floats(-0.02, 0.02),
    radius=st.floats(0.02, 0.04),
    standoff=st.floats(-0.005, 0.015),
)
def test_every_candidate_faces_the_object_through_free_space(dx, dz, radius, standoff):
    target = np.asarray(APPLE.position) + np.array([dx, 0.0, dz])
    cands = approach_candidates(GRID, target, radius, standoff=standoff)
    assert cands  # above and beside the apple stays open
    seen_partial = False
    for i, c in enumerate(cands):
        a = np.asarray(c.approach)
        assert abs(np.linalg.norm(a) - 1) < 1e-9
        assert np.allclose(c.position, target - a * (radius + standoff))
        assert c.target is not None and np.allclose(c.target, target)
        clear = clear_lengths(GRID, target, radius, -a[None], CARVE_MARGIN, 0.2)[0]
        # clear for at least min_clear (6 cm); wholly clear ones come first
        assert clear >= 0.06
        assert not (seen_partial and clear >= 0.2)
        seen_partial |= bool(clear < 0.2)
        assert a[2] < 0.2 + 1e-9  # never from below the object's centre
        for other in cands[:i]:
            assert a @ np.asarray(other.approach) <= 0.9


@settings(max_examples=25, deadline=None)
@given(gap=st.floats(0.03, 0.15))
def test_clear_length_is_the_distance_to_the_first_occupied_voxel(gap):
    """A wall `gap` m beyond the apple's surface along +y: the ray's clear length never
    exceeds the gap and falls short of it by at most 1.5 voxels (the wall's voxels reach up to
    a voxel before it, rays are sampled every half voxel); the other direction stays clear."""
    c = np.asarray(APPLE.position)
    y = c[1] + APPLE.radius + gap + 0.0025
    grid = voxelise([Box(name="wall", position=(c[0], y, c[2]), size=(0.3, 0.005, 0.3))])
    dirs = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    clear = clear_lengths(grid, c, APPLE.radius, dirs, 0.0, 0.2)
    assert gap - 1.5 * grid.voxel - 1e-9 <= clear[0] <= gap + 1e-9
    assert clear[1] == 0.2


def test_a_short_radius_estimate_still_gets_candidates_through_the_margin():
    """Perception located the apple with half its radius: its own surface voxels surround the
    estimated sphere. Rays starting at the estimated surface are all blocked by them; rays
    starting beyond the carve margin are not."""
    small = APPLE.radius / 2
    centre = np.asarray(APPLE.position)
    assert approach_candidates(GRID, centre, small, margin=0.0) == []
    cands = approach_candidates(GRID, centre, small)
    assert cands
    # the leaf in front (towards the arm) blocks the direct approach
    assert all(np.asarray(c.approach)[0] < 0.95 for c in cands)


def test_partly_clear_directions_fill_in_when_none_is_wholly_clear():
    """An apple in a box of leaves 12 cm from its centre on every side and above: no ray is
    clear for the soft segment's length, but ~8 cm (more than min_clear) are, so candidates
    still come, the longest clear first; none when the whole length is required."""
    c = np.asarray(APPLE.position)
    walls = [
        Box(name="front", position=(c[0] - 0.12, c[1], c[2]), size=(0.005, 0.4, 0.4)),
        Box(name="left", position=(c[0], c[1] - 0.12, c[2]), size=(0.4, 0.005, 0.4)),
        Box(name="right", position=(c[0], c[1] + 0.12, c[2]), size=(0.4, 0.005, 0.4)),
        Box(name="back", position=(c[0] + 0.12, c[1], c[2]), size=(0.005, 0.4, 0.4)),
        Box(name="roof", position=(c[0], c[1], c[2] + 0.12), size=(0.4, 0.4, 0.005)),
    ]
    grid = voxelise([TABLE, APPLE, *walls])
    cands = approach_candidates(grid, c, APPLE.radius, count=4)
    assert len(cands) == 4
    out = -np.array([x.approach for x in cands])
    clear = clear_lengths(grid, c, APPLE.radius, out, CARVE_MARGIN, 0.2)
    assert (clear < 0.2).all() and (clear >= 0.06).all()
    assert np.all(np.diff(np.round(clear, 2)) <= 0)  # longest clear first
    assert approach_candidates(grid, c, APPLE.radius, count=4, min_clear=0.2) == []


def box_surface(box: Box, n: int = 3000, seed: int = 0) -> np.ndarray:
    """Points (n, 3) m on an axis-aligned box's faces."""
    rng = np.random.default_rng(seed)
    half = np.asarray(box.size) / 2
    pts = rng.uniform(-half, half, (n, 3))
    axis = rng.integers(0, 3, n)
    pts[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1, 1) * half[axis]
    return pts + np.asarray(box.position)


CUBE = Box(name="cube", position=(0.7, 0.0, 0.025), size=(0.05, 0.05, 0.05))


@settings(max_examples=25, deadline=None)
@given(standoff=st.floats(0.0, 0.015), dx=st.floats(-0.005, 0.005), dy=st.floats(-0.005, 0.005))
def test_a_box_is_approached_to_its_face_not_its_enclosing_sphere(standoff, dx, dy):
    """With the reconstructed surface points, each candidate's tip lies outside the box and at
    most `standoff` off it along its ray (plus the points' spacing; nearer an edge the box's
    nearest point is nearer than the ray's), where the enclosing sphere (radius 4.3 cm) leaves
    it up to 1.8 cm short; the approach direction is unchanged."""
    from hyreach.primitive_sdf import signed_distance

    grid = voxelise([TABLE, CUBE])
    target = np.asarray(CUBE.position) + np.array([dx, dy, 0.0])
    enclosing = float(np.linalg.norm(CUBE.size) / 2)
    surface = box_surface(CUBE)
    shaped = approach_candidates(grid, target, enclosing, standoff=standoff, surface=surface)
    sphere = approach_candidates(grid, target, enclosing, standoff=standoff)
    assert shaped and len(shaped) == len(sphere)
    for a, b in zip(shaped, sphere, strict=True):
        assert np.allclose(a.approach, b.approach)
        gap = float(signed_distance(CUBE, np.asarray(a.position)[None])[0])
        assert -0.002 < gap < standoff + 0.004
        assert signed_distance(CUBE, np.asarray(b.position)[None])[0] >= gap - 1e-9


def test_surface_distances_fall_back_to_the_sphere_where_no_point_is_near():
    from hyreach.approach import surface_distances

    up, side = np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]])
    top = np.array([[0.0, 0.0, 0.02], [0.003, 0.0, 0.019]])  # only the top face was seen
    assert abs(surface_distances(np.zeros(3), 0.04, up, top)[0] - 0.0195) < 1e-12  # their mean
    assert surface_distances(np.zeros(3), 0.04, side, top)[0] == 0.04
    assert surface_distances(np.zeros(3), 0.04, up, np.zeros((0, 3)))[0] == 0.04


def test_a_candidates_approach_cone_keeps_the_goal_in_the_cameras_view():
    """The camera looks along the tip: a goal configuration within a candidate's cone has the
    goal's centre inside the camera's smaller half field of view, with room for the located
    centre's error (SR@2cm needs the goal in view)."""
    import math

    from hyreach import DEFAULT_ARM
    from hyreach.goals import GoalCandidate

    cam = DEFAULT_ARM.camera
    half_fov = math.radians(min(cam.hfov_deg, cam.vfov_deg) / 2)
    assert GoalCandidate(position=(0.0, 0.0, 0.0)).angle_tolerance <= half_fov - math.radians(3)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
    st.floats(0.01, 0.1), st.floats(0.01, 0.2),
)  # fmt: skip
def test_an_objects_extent_ends_on_its_surface(x, y, z, radius, half_height):
    """`object_extent` along any direction ends on the sphere, or on the upright cylinder."""
    from hyreach.goals import object_extent

    d = np.array([x, y, z])
    if np.linalg.norm(d) < 1e-3:
        return
    d /= np.linalg.norm(d)
    assert object_extent(d, radius)[0] == radius
    p = object_extent(d, radius, half_height)[0] * d
    on_side = np.isclose(np.hypot(p[0], p[1]), radius) and abs(p[2]) <= half_height + 1e-9
    on_cap = np.isclose(abs(p[2]), half_height) and np.hypot(p[0], p[1]) <= radius + 1e-9
    assert on_side or on_cap


def test_an_upright_objects_half_height_travels_with_its_candidates():
    """A 20 cm tall bottle (radius 3 cm), voxelised: its candidates carry its half height (the
    planner's goal region places goals on its cylinder), and are those of its sphere."""
    from hyreach.scene.schema import Cylinder

    centre, r, hh = np.array([0.6, 0.0, 0.1]), 0.03, 0.1
    grid = voxelise([Cylinder(name="bottle", position=tuple(centre), radius=r, length=2 * hh)])
    cands = approach_candidates(grid, centre, r, standoff=0.01, half_height=hh)
    sphere = approach_candidates(grid, centre, r, standoff=0.01)
    assert cands and all(c.target_half_height == hh for c in cands)
    assert [c.position for c in cands] == [c.position for c in sphere]
