"""A sphere behind the rim of a hole located from its clipped masks, occlusion allowed for."""

from __future__ import annotations

import numpy as np
import pytest

from workers.perception.silhouettes import silhouette_ray, sphere_from_silhouettes
from workers.perception.sphere_fit import fit_visible_sphere
from workers.perception.visibility import ViewDepths

from . import hole_scene
from .synthetic import detection


@pytest.fixture(scope="module")
def scene():
    views, masks = hole_scene.views()
    return views, masks, ViewDepths(views, hole_scene.cloud())


def test_the_rim_clips_every_view(scene):
    views, masks, _ = scene
    for v, m in zip(views, masks, strict=True):
        whole = hole_scene.render(v.T_world_cam, with_board=False)[1]
        assert 0 < m.sum() < 0.85 * whole.sum()


@pytest.mark.parametrize("offset", [-0.05, 0.0, 0.04])
def test_clipped_masks_locate_the_sphere(scene, offset):
    views, masks, depths = scene
    centre0 = hole_scene.CENTRE + np.array([-1.0, 0.0, 1.0]) / np.sqrt(2) * offset
    fit = fit_visible_sphere(
        views,
        list(enumerate(masks)),
        depths,
        [(centre0, 0.04), (centre0 + np.array([0.04, 0.0, -0.04]), 0.04)],
        (0.02, 0.06),
    )
    assert fit is not None
    c, r, rms = fit
    assert np.linalg.norm(c - hole_scene.CENTRE) < 0.006
    assert abs(r - hole_scene.RADIUS) < 0.004
    assert rms < 0.001


def test_enclosing_circles_of_clipped_masks_do_not(scene):
    """The reason for the fit: the clipped masks' enclosing circles miss the centre."""
    views, masks, _ = scene
    rays = [silhouette_ray(v, detection(m)) for v, m in zip(views, masks, strict=True)]
    fit = sphere_from_silhouettes([r for r in rays if r is not None])
    assert fit is None or np.linalg.norm(fit[0] - hole_scene.CENTRE) > 0.006


def test_fewer_than_two_views_give_none(scene):
    views, masks, depths = scene
    assert (
        fit_visible_sphere(
            views, [(0, masks[0])], depths, [(hole_scene.CENTRE, 0.03)], (0.02, 0.06)
        )
        is None
    )
