"""The sweep steps every dimension systematically over its range, deterministically."""

from __future__ import annotations

import numpy as np

from workers.control.sweep import SweepSpec


def test_every_coordinate_is_stratified():
    spec = SweepSpec(n_samples=256, seed=4)
    c = spec.coords()
    for d in range(c.shape[1]):
        counts = np.histogram(c[:, d], bins=16, range=(0, 1))[0]
        assert np.all(counts == 16), (d, counts)


def test_actuations_deterministic_and_in_bounds():
    a, b = SweepSpec(n_samples=200), SweepSpec(n_samples=200)
    np.testing.assert_array_equal(a.actuations, b.actuations)
    lo, hi = a.bounds()
    assert np.all(a.actuations >= lo - 1e-12) and np.all(a.actuations <= hi + 1e-12)
    assert np.ptp(a.actuations[:, 6:], axis=0).min() > 90.0  # pressures span 0..100 kPa


def test_nearest_order_shortens_moves():
    near = SweepSpec(n_samples=512).actuations
    sobol = SweepSpec(n_samples=512, order="sobol").actuations
    step = lambda u: np.abs(np.diff(u[:, :6], axis=0)).max(axis=1).mean()  # noqa: E731
    assert step(near) < 0.5 * step(sobol)
    np.testing.assert_allclose(np.sort(near, axis=0), np.sort(sobol, axis=0))
