"""Shape fits on sampled surfaces of known geometry (visible side only, with noise)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach.se3 import Array
from workers.perception.shapes import TOP_BAND, round_centre, upright_centre

NOISE = 0.001  # m: the per-axis noise on every sampled point


def sphere_cap(centre: Array, radius: float, view_dir: Array, half_angle: float, n: int, rng):
    """Points (n, 3) on the part of the sphere facing a camera that looks along `view_dir`,
    within `half_angle` rad of the point nearest the camera, with 1 mm noise."""
    d = rng.normal(size=(n * 20, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d @ -view_dir >= np.cos(half_angle)][:n]
    return centre + d * radius + rng.normal(0, 0.001, d.shape)


@settings(max_examples=20, deadline=None)
@given(
    centre=st.tuples(st.floats(0.6, 0.9), st.floats(-0.2, 0.2), st.floats(0.03, 0.2)).map(np.array),
    radius=st.floats(0.025, 0.05),
    half_angle=st.floats(0.35, 1.2),
    seed=st.integers(0, 1000),
)
def test_round_centre_lies_behind_a_visible_cap(
    centre: Array, radius: float, half_angle: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    view_dir = centre - np.array([0.4, 0.0, 0.45])
    view_dir /= np.linalg.norm(view_dir)
    pts = sphere_cap(centre, radius, view_dir, half_angle, 150, rng)
    c = round_centre(pts, radius, view_dir)
    assert np.linalg.norm(c - centre) < 0.35 * radius
    assert (c - pts.mean(axis=0)) @ view_dir > 0  # on the far side of the cap


@settings(max_examples=20, deadline=None)
@given(
    axis=st.tuples(st.floats(0.6, 0.9), st.floats(-0.2, 0.2)).map(np.array),
    radius=st.floats(0.025, 0.05),
    height=st.floats(0.05, 0.14),
    support=st.floats(-0.01, 0.2),
    seed=st.integers(0, 1000),
)
def test_upright_centre_from_top_face_and_support(
    axis: Array, radius: float, height: float, support: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    top_z = support + height
    r = radius * np.sqrt(rng.uniform(0, 1, 300))
    a = rng.uniform(0, 2 * np.pi, 300)
    top = np.c_[axis + np.c_[r * np.cos(a), r * np.sin(a)], np.full(300, top_z)]
    a = rng.uniform(np.pi * 0.6, np.pi * 1.4, 100)  # the side facing a camera at lower x
    side = np.c_[axis + radius * np.c_[np.cos(a), np.sin(a)], rng.uniform(support, top_z, 100)]
    pts = np.vstack([top, side]) + rng.normal(0, NOISE, (400, 3))
    ring_r = radius + rng.uniform(0.015, 0.05, 200)
    a = rng.uniform(0, 2 * np.pi, 200)
    table = np.c_[axis + ring_r[:, None] * np.c_[np.cos(a), np.sin(a)], np.full(200, support)]
    out = upright_centre(pts, table + rng.normal(0, NOISE, table.shape), radius)
    assert out is not None
    c, r_fit, h_fit = out
    # The axis is the centroid of the points in the top band: the face's 300 points plus the
    # n_rim side points within TOP_BAND of the top (the estimator cannot tell them apart).
    # The face's own centroid errs by its sampling error: 300 points uniform on a disk of
    # radius R, with NOISE, give std sigma = sqrt(R^2/4 + NOISE^2)/sqrt(300) per axis
    # (1.45 mm at R = 5 cm), Rayleigh in the plane, P(|e| > k sigma) = exp(-k^2/2): the fixed
    # 4 mm bound was 2.8 sigma there (about 2 % of such cases failed); 5 sigma is one in
    # 270 000. Each rim point lies within R + 3 NOISE of the axis, so the rim moves the band's
    # (weighted) centroid at most n_rim (R + 3 NOISE) / (300 + n_rim) further from the axis,
    # and at most n_rim (R + 3 NOISE + 5 sigma) / (300 + n_rim) from the face's centroid.
    sigma = np.sqrt(radius**2 / 4 + NOISE**2) / np.sqrt(300)
    n_rim = int(np.count_nonzero(pts[300:, 2] >= top_z - TOP_BAND))
    pull = n_rim * (radius + 3 * NOISE) / (300 + n_rim)
    assert np.linalg.norm(c[:2] - axis) < 5 * sigma + pull
    face = pts[:300, :2].mean(axis=0)  # what the estimator could reach from these points
    assert (
        np.linalg.norm(c[:2] - face)
        <= n_rim * (radius + 3 * NOISE + 5 * sigma) / (300 + n_rim) + 1e-9
    )
    assert abs(c[2] - (support + 0.5 * height)) < 0.005
    assert abs(r_fit - radius) < 0.005
    assert abs(h_fit - height) < 0.01


def test_upright_centre_needs_a_top_face() -> None:
    side = np.c_[np.full(50, 0.8), np.linspace(-0.02, 0.02, 50), np.linspace(0.0, 0.1, 50)]
    assert upright_centre(side[:5], np.zeros((0, 3)), 0.03) is None
