"""The goal located from one close tip view by its silhouette's size (`sighting`), on exact
sphere silhouettes (per-pixel ray casts), whole and clipped by the image border."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.sight_messages import (
    MAX_SIGHT_VIEWS,
    ViewSighting,
    decode_sight_request,
    decode_sighting,
    encode_sight_request,
)
from workers.perception.sighting import fit_cone, sight_one, silhouette_cone
from workers.perception.worker import PerceptionService

from .synthetic import detection, look_at

CAM = DEFAULT_ARM.camera


def sphere_mask(T_world_cam: Array, centre: Array, radius: float) -> np.ndarray:
    """Pixels (H, W) whose rays hit the sphere."""
    u, v = np.meshgrid(np.arange(CAM.width) + 0.5, np.arange(CAM.height) + 0.5)
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(CAM.K).T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    c_cam = T_world_cam[:3, :3].T @ (centre - T_world_cam[:3, 3])
    along = rays @ c_cam
    miss = np.linalg.norm(rays * along[..., None] - c_cam, axis=-1)
    return (miss <= radius) & (along > 0)


def view_of(T: Array, mask: np.ndarray) -> CameraView:
    rgb = np.zeros((CAM.height, CAM.width, 3), np.uint8)
    rgb[mask] = (200, 20, 18)
    return CameraView(rgb, T, CAM.K, 0.0)  # type: ignore[arg-type]


def test_fit_cone_is_exact_on_part_of_a_cone():
    axis = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    a = np.cross(axis, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    t = np.linspace(0.2, 1.4, 40)[:, None]
    alpha = 0.5
    rays = np.cos(alpha) * axis + np.sin(alpha) * (np.cos(t) * a + np.sin(t) * b)
    fit = fit_cone(rays)
    assert fit is not None
    got, angle = fit
    assert np.allclose(got, axis, atol=1e-9) and abs(angle - alpha) < 1e-9
    assert fit_cone(rays[:2]) is None


@settings(max_examples=25, deadline=None)
@given(
    gap=st.floats(0.02, 0.10),
    lateral=st.floats(-0.02, 0.02),
    radius=st.floats(0.025, 0.045),
)
def test_a_sphere_is_located_from_one_view_whole_or_clipped(gap, lateral, radius):
    cam = np.array([0.5, 0.0, 0.3])
    T = look_at(cam, cam + np.array([1.0, 0.0, 0.0]))
    centre = cam + np.array([gap + radius, lateral, 0.3 * lateral])
    mask = sphere_mask(T, centre, radius)
    s = sight_one(view_of(T, mask), 0, detection(mask), radius)
    if mask.all():  # the sphere fills the view: no outline, no size
        assert s.centre_m is None and s.clipped
        return
    assert s.centre_m is not None
    surface = np.linalg.norm(s.centre_m - cam) - radius
    # a few mm at the distances the final check works at, clipped silhouettes included
    assert abs(surface - gap) < 0.004 + 0.05 * gap, (s.clipped, surface, gap)
    assert np.linalg.norm(s.centre_m - centre) < 0.006 + 0.08 * gap


def test_a_clipped_silhouette_is_fitted_beyond_the_image():
    cam = np.array([0.5, 0.0, 0.3])
    T = look_at(cam, cam + np.array([1.0, 0.0, 0.0]))
    centre = cam + np.array([0.055, 0.0, 0.0])  # 2 cm off a 3.5 cm sphere: fills the view
    mask = sphere_mask(T, centre, 0.035)
    cone = silhouette_cone(view_of(T, mask), mask)
    assert cone is not None
    _, alpha, clipped = cone
    assert clipped and np.tan(alpha) * CAM.fx > CAM.height / 2
    # the enclosing circle of the clipped mask alone would place it much farther
    s = sight_one(view_of(T, mask), 0, detection(mask), 0.035)
    assert abs(np.linalg.norm(s.centre_m - cam) - 0.055) < 0.004


def test_messages_round_trip_and_refuse_bad_requests():
    T = look_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    views = [view_of(T, np.zeros((CAM.height, CAM.width), bool))] * 2
    req, got = decode_sight_request(
        encode_sight_request("the red apple", views, 0.035, np.array([0.1, 0.0, 0.0]))
    )
    assert req.radius == 0.035 and req.expected == (0.1, 0.0, 0.0) and len(got) == 2
    with pytest.raises(ValueError):
        encode_sight_request("the red apple", views, 0.0)
    from hyreach.wire import WireError

    with pytest.raises(WireError, match="at most"):
        decode_sight_request(
            encode_sight_request("apple", views * (MAX_SIGHT_VIEWS // 2 + 1), 0.03)
        )


def test_the_worker_sights_a_red_ball_and_reports_an_empty_view():
    cam = np.array([0.5, 0.0, 0.3])
    T = look_at(cam, cam + np.array([1.0, 0.0, 0.0]))
    centre = cam + np.array([0.11, 0.01, 0.0])
    ball = view_of(T, sphere_mask(T, centre, 0.035))
    empty = view_of(T, np.zeros((CAM.height, CAM.width), bool))
    rep = decode_sighting(
        PerceptionService().sight(encode_sight_request("the red ball", [ball, empty], 0.035))
    )
    assert len(rep.sightings) == 2 and rep.sightings[1] is None
    s = rep.sightings[0]
    assert isinstance(s, ViewSighting) and s.centre_m is not None
    assert np.linalg.norm(np.asarray(s.centre_m) - centre) < 0.01


def test_a_view_filled_by_another_colour_is_not_the_goal_found_in_green():
    """A brown board pressed against the camera fills the view: for "the cube" (any colour a
    cube may have) it is a colour fill, unless the goal's own bands (green, as exploration
    found it) are given; a green fill still is one."""
    from workers.perception.detection.query import parse_query
    from workers.perception.sighting import colour_fill, sight

    query = parse_query("the cube")
    board = np.zeros((CAM.height, CAM.width, 3), np.uint8)
    board[:] = (90, 60, 30)
    filled = colour_fill(board, query)
    assert filled is not None and filled.band == "brown"
    assert colour_fill(board, query, ("green",)) is None
    green = board.copy()
    green[:] = (51, 166, 64)
    got = colour_fill(green, query, ("green",))
    assert got is not None and got.band == "green"
    T = np.eye(4)
    views = [CameraView(board, T, CAM.K, 0.0), CameraView(green, T, CAM.K, 0.0)]  # type: ignore[arg-type]
    found = sight(query, views, 0.03, bands=("green",))
    assert found[0] is None and found[1] is not None
