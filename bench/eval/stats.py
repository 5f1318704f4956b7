"""Interval estimates for the tables: Wilson score intervals for rates, mean and standard
deviation (and a normal 95% interval of the mean) for errors."""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054  # two-sided 95% normal quantile


@dataclass(frozen=True)
class Rate:
    """`k` successes of `n` trials, with the 95% Wilson interval [lo, hi]."""

    k: int
    n: int
    lo: float
    hi: float

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else float("nan")


def wilson(k: int, n: int, z: float = Z95) -> Rate:
    """The Wilson score interval of a binomial proportion k/n (n = 0: the whole [0, 1])."""
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return Rate(0, 0, 0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact at the ends (no rounding residue)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return Rate(k, n, lo, hi)


@dataclass(frozen=True)
class Spread:
    """Mean, sample standard deviation and count of finite values; `half` is the 95% normal
    half-width of the mean (1.96 s / sqrt(n))."""

    mean: float
    std: float
    n: int

    @property
    def half(self) -> float:
        return Z95 * self.std / math.sqrt(self.n) if self.n > 1 else float("nan")


def spread(values: list[float | None]) -> Spread:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return Spread(float("nan"), float("nan"), 0)
    m = sum(v) / len(v)
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return Spread(m, s, len(v))
