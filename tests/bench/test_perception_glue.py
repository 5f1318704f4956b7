"""The perception-glue benchmark's peers are the same computations in their previous form: the
strided projection gives the same pixels, the finite-difference fit the same sphere, and each
context restores the current form when it ends."""

import numpy as np

from bench.perception_glue import numeric_jacobian, strided_fusion
from hyreach.state import CameraView
from workers.perception import fusion, silhouettes
from workers.perception.silhouettes import SilhouetteRay, _joint_fit


def _view() -> CameraView:
    T = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = [0.1, -0.05, 0.2]
    K = np.array([[277.0, 0.0, 160.0], [0.0, 277.0, 120.0], [0.0, 0.0, 1.0]])
    return CameraView(np.zeros((240, 320, 3), np.uint8), T, K, 0.0)


def test_the_strided_projection_is_the_same_projection():
    view = _view()
    pts = np.random.default_rng(0).uniform([-0.2, -0.2, 0.4], [0.4, 0.2, 1.0], (5000, 3))
    now = fusion.project(view, pts)
    with strided_fusion():
        assert (
            fusion._dense(view.K.T) is not None and not fusion._dense(view.K.T).flags.c_contiguous
        )
        then = fusion.project(view, pts)
    assert fusion._dense(view.K.T).flags.c_contiguous  # restored
    for a, b in zip(now, then, strict=True):
        assert np.allclose(a, b, rtol=0, atol=1e-9)


def test_the_finite_difference_fit_finds_the_same_sphere():
    centre, radius = np.array([0.6, 0.1, 0.2]), 0.035
    rays = []
    for origin in ([0.3, 0.0, 0.4], [0.35, 0.2, 0.35], [0.3, -0.1, 0.25]):
        o = np.asarray(origin)
        d = (centre - o) / np.linalg.norm(centre - o)
        alpha = float(np.arcsin(radius / np.linalg.norm(centre - o)))
        rays.append(SilhouetteRay(o, d, alpha, 1000.0))
    x0, r0 = centre + 0.02, 0.03
    now = _joint_fit(rays, x0, r0)
    with numeric_jacobian():
        then = _joint_fit(rays, x0, r0)
    assert silhouettes.least_squares.__name__ == "least_squares"  # restored
    assert np.linalg.norm(now[0] - centre) < 1e-6 and abs(now[1] - radius) < 1e-6
    assert np.linalg.norm(now[0] - then[0]) < 1e-6 and abs(now[1] - then[1]) < 1e-6
