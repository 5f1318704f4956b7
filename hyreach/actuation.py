"""Actuation vectors and their safety clipping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hyreach.arm_description import N_ACTUATIONS
from hyreach.errors import LimitError
from hyreach.se3 import Array

ACTUATION_NAMES = (
    "shoulder_pan",
    "shoulder_lift",
    "elbow",
    "wrist_1",
    "wrist_2",
    "wrist_3",
    "chamber_1",
    "chamber_2",
    "chamber_3",
)


@dataclass(frozen=True)
class ClipResult:
    """`applied` (9,) is what will be sent; `clipped` (9,) bool marks the entries that changed."""

    applied: Array
    clipped: Array

    @property
    def any_clipped(self) -> bool:
        return bool(self.clipped.any())

    def describe(self) -> str:
        """Human-readable list of the clipped entries, empty when nothing was clipped."""
        return ", ".join(ACTUATION_NAMES[i] for i in np.flatnonzero(self.clipped))


def validate_actuation(u: object) -> Array:
    """Return `u` as a float (9,) array or raise `LimitError` naming what is wrong."""
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError) as exc:
        raise LimitError(f"actuation must be {N_ACTUATIONS} numbers: {exc}") from exc
    if arr.shape != (N_ACTUATIONS,):
        raise LimitError(
            f"actuation must have {N_ACTUATIONS} entries (6 joints rad, 3 pressures kPa), "
            f"got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        names = ", ".join(ACTUATION_NAMES[i] for i in np.flatnonzero(bad))
        raise LimitError(f"actuation has non-finite entries: {names}")
    return arr


def clip_actuation(u: object, lower: Array, upper: Array) -> ClipResult:
    """Validate `u` and clip it into [lower, upper] (9,), reporting what was clipped."""
    arr = validate_actuation(u)
    applied = np.clip(arr, lower, upper)
    return ClipResult(applied=applied, clipped=applied != arr)
