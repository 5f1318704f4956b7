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

from .synthetic import (
    board_fringe,
    board_inside,
    camera_grid,
    plane_distance,
    render_board,
    render_plane,
    texture,
)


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


@pytest.fixture(scope="module", params=[1.0, 0.1], ids=["textured", "faint"])
def board_views(request):
    """The board in front of the plane; the plane's texture at full contrast or at a tenth
    of it (a faint background, into which matching fattens the board by up to 1.2 cm)."""
    tex = texture(seed=0).astype(float)
    tex = (tex * request.param + 128 * (1 - request.param)).astype(np.uint8)
    board_tex = texture(size=256, seed=1)
    return request.param, [render_board(T, tex, board_tex) for T in camera_grid()]


def test_the_fattened_fringe_is_trimmed_and_the_board_kept(board_views):
    """A board 10 cm in front of a plane: without the trim, matching puts points at the
    board's depth past its outline (foreground fattening: hundreds of points 2 mm or more
    past it against the faint plane); with it, a twentieth of them remain (against the
    textured plane no more than before), while the board keeps its surface points."""
    contrast, views = board_views
    plain = StereoReconstructor(edge_radius=0).reconstruct(views)
    trimmed = StereoReconstructor().reconstruct(views)
    fringe_plain = int(board_fringe(plain.points, 0.002).sum())
    fringe_trimmed = int(board_fringe(trimmed.points, 0.002).sum())
    if contrast < 1:
        assert fringe_plain > 300  # the fattening is there to trim
        assert fringe_trimmed <= 0.05 * fringe_plain
    else:
        assert fringe_trimmed <= fringe_plain
    assert board_inside(trimmed.points).sum() >= 0.95 * board_inside(plain.points).sum()
    back = trimmed.points[~board_inside(trimmed.points) & ~board_fringe(trimmed.points)]
    assert np.median(plane_distance(back)) < 0.003


def test_foreground_edges_mark_the_near_side_of_a_depth_jump():
    from workers.perception.fusion import foreground_edges

    depth = np.full((20, 30), 0.5, np.float32)
    depth[:, 15:] = 0.3  # the near side
    depth[0, :] = np.nan
    edges = foreground_edges(depth, 3, 0.05)
    assert edges[5:, 15:18].all() and not edges[5:, 18:].any()
    assert not edges[:, :15].any()  # the far side never
    assert not edges[0].any()  # nor a pixel with no depth
    assert not foreground_edges(depth, 0, 0.05).any()


def test_the_fringe_grows_through_flat_image_and_stops_at_an_image_edge():
    """The depth jump at column 15, the object's true outline (an image edge) at column 20:
    columns 15-19 carry the object's depth over flat background, and only they are trimmed."""
    from workers.perception.fusion import fattened_fringe

    depth = np.full((20, 40), 0.5, np.float32)
    depth[:, 15:] = 0.3
    rgb = np.full((20, 40, 3), 100, np.uint8)
    rgb[:, 20:] = np.random.default_rng(0).integers(0, 255, (20, 20, 3))  # textured object
    fringe = fattened_fringe(depth, rgb, 10, 0.05, 6.0)
    assert fringe[2:-2, 15:19].all()
    assert not fringe[:, 20:].any() and not fringe[:, :15].any()
    assert not fattened_fringe(depth, rgb, 0, 0.05, 6.0).any()
