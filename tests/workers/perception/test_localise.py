"""Locating a goal seen only through a hole whose rim clips it in every view."""

from __future__ import annotations

import numpy as np
import pytest

from workers.perception.cloud import PointCloud
from workers.perception.detection.query import parse_query
from workers.perception.localise import locate

from . import hole_scene
from .synthetic import detection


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
