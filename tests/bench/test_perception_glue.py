"""The perception-glue benchmark's peer is the same computation in its previous form: the
strided projection gives the same pixels, and the context restores the current form."""

import numpy as np

from bench.perception_glue import strided_fusion
from hyreach.state import CameraView
from workers.perception import fusion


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


def test_one_look_at_a_time_solves_the_same_problems_alone():
    from bench.perception_glue import one_look_at_a_time
    from hyreach import DEFAULT_ARM
    from workers.perception import exploration

    home = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0, 0, 0, 0])
    c0 = exploration.camera_of(home, DEFAULT_ARM)[0, :3, 3]
    rng = np.random.default_rng(2)
    at = c0 + rng.uniform(-0.15, 0.15, (5, 3))
    towards = c0 + np.array([0.35, 0.0, 0.0]) + rng.uniform(-0.1, 0.1, (5, 3))
    starts = np.repeat(home[None], 5, axis=0)
    batch = exploration.look_ik_batch
    together = batch(starts, at, towards, DEFAULT_ARM)
    with one_look_at_a_time():
        assert exploration.look_ik_batch is not batch
        alone = exploration.look_ik_batch(starts, at, towards, DEFAULT_ARM)
    assert exploration.look_ik_batch is batch  # restored
    assert np.array_equal(together[0], alone[0]) and np.array_equal(together[1], alone[1])
