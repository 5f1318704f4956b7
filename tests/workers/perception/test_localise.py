"""Locating a goal seen only through a hole whose rim clips it in every view."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from hyreach import DEFAULT_ARM
from hyreach.state import CameraView
from workers.perception.cloud import PointCloud
from workers.perception.detection.query import parse_query
from workers.perception.localise import locate, silhouette_half_width

from . import hole_scene
from .synthetic import detection, look_at


@pytest.mark.parametrize("sphere_points", [False, True])
def test_a_sphere_clipped_by_a_hole_is_located_within_4_mm(sphere_points):
    """With no reconstructed point on the sphere (stereo through a hole often finds none) the
    clipped masks alone locate it; with its facing surface reconstructed, as well. (Enclosing
    circles of the clipped masks put it about 1 cm off.)"""
    views, masks = hole_scene.views()
    full = hole_scene.cloud()
    keep = np.ones(len(full), bool)
    if not sphere_points:
        keep = ~np.all(full.colors == hole_scene.RED, axis=1)
    cloud = PointCloud(full.points[keep], full.colors[keep], full.confidence[keep])
    found = locate(parse_query("the red apple"), views, [[detection(m)] for m in masks], cloud)
    assert found
    assert np.linalg.norm(found[0].position - hole_scene.CENTRE) < 0.004
    assert abs(found[0].radius - hole_scene.RADIUS) < 0.004


def _cylinder_view(camera: np.ndarray, centre: np.ndarray, radius: float, half_height: float):
    """A blank view from `camera` (3,) looking at an upright cylinder's `centre`, and the
    cylinder's mask in it (its solid's points projected, holes closed)."""
    T = look_at(camera, centre)
    K = DEFAULT_ARM.camera.K
    H, W = DEFAULT_ARM.camera.height, DEFAULT_ARM.camera.width
    g = np.random.default_rng(0)
    n = 200_000
    rr = radius * np.sqrt(g.random(n))
    a = g.uniform(0, 2 * np.pi, n)
    pts = centre + np.stack(
        [rr * np.cos(a), rr * np.sin(a), g.uniform(-half_height, half_height, n)], 1
    )
    pc = (pts - T[:3, 3]) @ T[:3, :3]
    u = np.round(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(int)
    ok = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    mask = np.zeros((H, W), bool)
    mask[v[ok], u[ok]] = True
    view = CameraView(np.zeros((H, W, 3), np.uint8), T, K, 0.0)
    return view, ndimage.binary_closing(mask, iterations=2)


@pytest.mark.parametrize("elevation", [0.2, 0.6])
def test_an_upright_cylinders_radius_is_read_from_its_silhouettes_width(elevation):
    """A mug (radius 4 cm, 10 cm tall) seen from 30 cm, level or from above: its mask's width
    across the image of the vertical gives its radius within 10 %; with its lower half hidden
    (an occluder in front) too; cut off by the image's border: no reading."""
    centre = np.array([0.8, -0.1, 0.05])
    camera = centre + 0.3 * np.array([-np.cos(elevation), 0.2, np.sin(elevation)])
    view, mask = _cylinder_view(camera, centre, 0.04, 0.05)
    r = silhouette_half_width(view, detection(mask, "mug", "blue"), centre)
    assert r is not None and abs(r - 0.04) <= 0.004, r
    rows = np.nonzero(mask.any(axis=1))[0]
    hidden = mask.copy()
    hidden[(rows[0] + rows[-1]) // 2 :] = False
    r = silhouette_half_width(view, detection(hidden, "mug", "blue"), centre)
    assert r is not None and abs(r - 0.04) <= 0.004, r
    cut = mask.copy()
    cut[:, : int(np.nonzero(mask.any(axis=0))[0].mean())] = False
    cut[:, 0] = mask[:, int(np.nonzero(mask.any(axis=0))[0].mean())]
    assert silhouette_half_width(view, detection(cut, "mug", "blue"), centre) is None
