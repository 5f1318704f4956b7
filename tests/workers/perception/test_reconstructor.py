"""Multi-view stereo on a synthetic scene of known geometry, and the reconstructor factory."""

import numpy as np
import pytest

from hyreach.errors import ConfigError
from workers.perception.messages import ReconstructionSettings
from workers.perception.reconstructor import (
    DEFAULT_RECONSTRUCTOR,
    StereoReconstructor,
    make_reconstructor,
)
from workers.perception.stereo import StereoSettings, pair_depth, pair_graph

from .synthetic import camera_grid, plane_distance, render_plane, texture


@pytest.fixture(scope="module")
def plane_views():
    tex = texture()
    return [render_plane(T, tex) for T in camera_grid()]


def test_pair_depth_matches_the_plane(plane_views):
    a, b = plane_views[0], plane_views[1]
    pd = pair_depth(a, b, 0, 1, StereoSettings())
    ok = np.isfinite(pd.depth)
    assert ok.mean() > 0.5  # most of the image matched
    # the true depth of the plane along a's optical axis at every pixel
    from workers.perception.fusion import backproject

    pts = backproject(a, np.nan_to_num(pd.depth))[ok]
    assert np.median(plane_distance(pts)) < 0.003


def test_multiview_reconstruction_within_tolerance(plane_views):
    cloud = StereoReconstructor().reconstruct(plane_views)
    assert len(cloud) > 10_000
    d = plane_distance(cloud.points)
    assert np.median(d) < 0.003 and np.percentile(d, 90) < 0.008
    assert cloud.colors.shape == (len(cloud), 3) and cloud.colors.dtype == np.uint8
    assert ((cloud.confidence > 0) & (cloud.confidence <= 1)).all()


def test_pairs_respect_baseline_limits(plane_views):
    s = StereoSettings()
    for i, j in pair_graph(plane_views, s):
        b = np.linalg.norm(plane_views[i].T_world_cam[:3, 3] - plane_views[j].T_world_cam[:3, 3])
        assert s.min_baseline <= b <= s.max_baseline and i != j


def test_stereo_needs_two_views(plane_views):
    with pytest.raises(ConfigError, match="two views"):
        StereoReconstructor().reconstruct(plane_views[:1])


def test_the_oracle_is_never_the_default():
    assert DEFAULT_RECONSTRUCTOR == "stereo"
    assert make_reconstructor().name == "stereo"
    assert ReconstructionSettings().method == "stereo"
    assert "oracle" not in ReconstructionSettings.model_fields["method"].annotation.__args__
    with pytest.raises(ConfigError, match="truth"):
        make_reconstructor("oracle")  # only with the simulator's truth, asked for by name
    with pytest.raises(ConfigError, match="unknown reconstructor"):
        make_reconstructor("mast3r")


def test_the_pair_cache_reuses_matched_pairs_and_changes_nothing(plane_views):
    """A second request with more views matches only the pairs it has not seen, and its cloud
    is the one matching everything again gives; a changed image is never taken for another."""
    from dataclasses import replace

    from workers.perception.reconstructor import PairCache

    cache = PairCache()
    first = StereoReconstructor(cache=cache)
    first.reconstruct(plane_views[:-2])
    assert first.timings["pairs_reused"] == 0
    again = StereoReconstructor(cache=cache)
    cloud = again.reconstruct(plane_views)
    assert 0 < again.timings["pairs_reused"] < again.timings["pairs"]
    fresh = StereoReconstructor().reconstruct(plane_views)
    np.testing.assert_array_equal(cloud.points, fresh.points)
    np.testing.assert_array_equal(cloud.colors, fresh.colors)
    # the same poses with other pixels: nothing is reused
    darker = [replace(v, rgb=(v.rgb // 2).astype(np.uint8)) for v in plane_views]
    other = StereoReconstructor(cache=cache)
    other.reconstruct(darker)
    assert other.timings["pairs_reused"] == 0


def test_the_pair_cache_is_bounded(plane_views):
    from workers.perception.reconstructor import PairCache

    cache = PairCache(size=3)
    recon = StereoReconstructor(cache=cache)
    recon.reconstruct(plane_views)
    assert recon.timings["pairs"] > 3 and len(cache._pairs) == 3
