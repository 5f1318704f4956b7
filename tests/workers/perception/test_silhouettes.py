"""A sphere located from exactly rendered silhouettes, some of them cut by an occluder."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from hyreach import DEFAULT_ARM
from hyreach.se3 import Array
from hyreach.state import CameraView
from workers.perception.silhouettes import (
    SIZE_WEIGHT,
    SilhouetteRay,
    _joint_fit,
    closest_point,
    ray_distance,
    silhouette_ray,
    sphere_from_silhouettes,
)

from .synthetic import detection, look_at


def sphere_mask(T: Array, centre: Array, radius: float) -> np.ndarray:
    """Exact silhouette (H, W) of the sphere: pixels whose ray passes within `radius`."""
    cam = DEFAULT_ARM.camera
    uu, vv = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    pix = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)])
    d = (T[:3, :3] @ (np.linalg.inv(cam.K) @ pix)).T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    w = centre - T[:3, 3]
    t = d @ w
    dist = np.linalg.norm(w[None] - t[:, None] * d, axis=1)
    return ((dist <= radius) & (t > 0)).reshape(cam.height, cam.width)


def view(T: Array) -> CameraView:
    cam = DEFAULT_ARM.camera
    return CameraView(np.zeros((cam.height, cam.width, 3), np.uint8), T, cam.K, 0.0)


@settings(max_examples=12, deadline=None)
@given(
    centre=st.tuples(st.floats(0.7, 0.85), st.floats(-0.1, 0.1), st.floats(0.03, 0.15)).map(
        np.array
    ),
    radius=st.floats(0.025, 0.04),
    cut=st.floats(0.3, 0.7),
)
def test_complete_silhouettes_locate_the_sphere_and_partial_ones_are_ignored(
    centre: Array, radius: float, cut: float
) -> None:
    cams = [np.array([0.45, y, 0.4]) for y in (-0.12, 0.0, 0.12)]
    rays = []
    for i, c in enumerate(cams):
        T = look_at(c, centre)
        mask = sphere_mask(T, centre, radius)
        rays.append(silhouette_ray(view(T), detection(mask)))
        if i < 2:  # the same views once more, their lower part hidden behind a rim
            ys, _ = np.nonzero(mask)
            partial = mask.copy()
            partial[int(ys.min() + cut * (ys.max() - ys.min())) :] = False
            rays.append(silhouette_ray(view(T), detection(partial)))
    fit = sphere_from_silhouettes([r for r in rays if r is not None])
    assert fit is not None
    x, r, spread = fit
    assert np.linalg.norm(x - centre) < 0.006  # silhouettes of 15-25 px, quantised
    assert abs(r - radius) < 0.003
    assert spread > np.radians(8.0)


def test_no_agreement_gives_none() -> None:
    centre = np.array([0.8, 0.0, 0.1])
    T = look_at(np.array([0.45, 0.0, 0.4]), centre)
    ray = silhouette_ray(view(T), detection(sphere_mask(T, centre, 0.03)))
    assert ray is not None
    assert sphere_from_silhouettes([ray]) is None


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 6),
    noise=st.floats(0.0, 0.01),
)
def test_the_joint_fit_with_its_jacobian_finds_the_numeric_jacobians_sphere(seed, n, noise):
    """`_joint_fit`'s analytic Jacobian lands where least squares with a numeric one does
    (rays from random cameras at a sphere, their directions and sizes perturbed)."""
    g = np.random.default_rng(seed)
    centre, radius = np.array([0.8, 0.0, 0.2]), 0.035
    rays = []
    for _ in range(n):
        origin = centre + g.normal(0, 1, 3) / 3 + np.array([-0.3, 0.0, 0.1])
        d = centre - origin + g.normal(0, noise, 3)
        dist = float(np.linalg.norm(centre - origin))
        alpha = float(np.arcsin(radius / dist)) * (1 + g.normal(0, noise))
        rays.append(SilhouetteRay(origin, d / np.linalg.norm(d), alpha, 100.0))
    x0 = closest_point(rays, [1.0] * n) + g.normal(0, 0.01, 3)
    x, r = _joint_fit(rays, x0, radius * 1.2)

    def residuals(p: Array) -> Array:
        lateral = [ray_distance(p[:3], q) for q in rays]
        size = [np.linalg.norm(p[:3] - q.origin) * np.sin(q.alpha) - p[3] for q in rays]
        return np.array(lateral + [SIZE_WEIGHT * s for s in size])

    ref = least_squares(residuals, np.r_[x0, radius * 1.2], method="lm", max_nfev=2000).x
    cost = float(np.sum(residuals(np.r_[x, r]) ** 2))
    assert cost <= 1.001 * float(np.sum(residuals(ref) ** 2)) + 1e-9
