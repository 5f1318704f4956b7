"""Wilson intervals and spreads against values computed by hand."""

import math

import pytest

from bench.eval.stats import spread, wilson


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        (0, 10, 0.0, 0.27753),  # upper = z^2 / (n + z^2)
        (10, 10, 0.72247, 1.0),
        (5, 10, 0.23659, 0.76341),
        (1, 1, 0.20654, 1.0),
        (9, 11, 0.52302, 0.94863),
    ],
)
def test_wilson_matches_known_values(k, n, lo, hi):
    r = wilson(k, n)
    assert r.lo == pytest.approx(lo, abs=1e-4) and r.hi == pytest.approx(hi, abs=1e-4)
    assert r.lo <= r.p <= r.hi


def test_wilson_edges_and_bad_input():
    assert (wilson(0, 0).lo, wilson(0, 0).hi) == (0.0, 1.0)
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson(3, 2)


def test_spread_ignores_missing_values():
    s = spread([1.0, None, 3.0, float("nan")])
    assert (s.mean, s.n) == (2.0, 2) and s.std == pytest.approx(math.sqrt(2))
    assert spread([]).n == 0
