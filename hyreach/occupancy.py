"""Voxel occupancy grids: what perception builds and the planner plans in.

A grid is axis-aligned in the world frame: voxel (i, j, k) covers
[origin + (i, j, k) * voxel, origin + (i + 1, j + 1, k + 1) * voxel) metres. Each voxel is
UNKNOWN (never observed), FREE (seen through) or OCCUPIED (a surface was reconstructed there).
Points outside the grid read as UNKNOWN. Lookups are vectorised over any batch shape.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from hyreach.errors import ConfigError
from hyreach.se3 import Array

UNKNOWN, FREE, OCCUPIED = np.uint8(0), np.uint8(1), np.uint8(2)
UnknownPolicy = Literal["occupied", "free"]
FORMAT_VERSION = 1


@dataclass
class OccupancyGrid:
    """`states` (nx, ny, nz) uint8 of UNKNOWN/FREE/OCCUPIED, `origin` (3,) m, `voxel` m."""

    states: NDArray[np.uint8]
    origin: Array
    voxel: float
    _clearance: dict[str, Array] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.states = np.ascontiguousarray(self.states, dtype=np.uint8)
        self.origin = np.asarray(self.origin, dtype=float).reshape(3)
        if self.states.ndim != 3:
            raise ConfigError(f"grid states must be 3-D, got shape {self.states.shape}")
        if not (self.voxel > 0 and np.isfinite(self.voxel)):
            raise ConfigError(f"voxel size must be a positive number of metres, got {self.voxel}")
        if self.states.max(initial=0) > OCCUPIED:
            raise ConfigError("grid states must be 0 (unknown), 1 (free) or 2 (occupied)")

    @classmethod
    def empty(
        cls, lower: Array, upper: Array, voxel: float, fill: np.uint8 = UNKNOWN
    ) -> OccupancyGrid:
        """A grid covering the box [lower, upper] (m) with every voxel set to `fill`."""
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if np.any(upper <= lower):
            raise ConfigError(f"grid bounds must satisfy lower < upper, got {lower} .. {upper}")
        shape = np.ceil((upper - lower) / voxel - 1e-9).astype(int)
        return cls(np.full(tuple(shape), fill, dtype=np.uint8), lower, float(voxel))

    @property
    def shape(self) -> tuple[int, int, int]:
        s = self.states.shape
        return (s[0], s[1], s[2])

    @property
    def upper(self) -> Array:
        """Upper corner (3,) m."""
        return self.origin + np.asarray(self.shape) * self.voxel

    def index(self, points: Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """Voxel indices (..., 3) of points (..., 3) m and whether each lies inside the grid."""
        idx = np.floor((np.asarray(points, dtype=float) - self.origin) / self.voxel).astype(
            np.int64
        )
        inside = np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=-1)
        return idx, inside

    def centers(self, idx: NDArray[np.int64]) -> Array:
        """World centres (..., 3) m of voxel indices (..., 3)."""
        return self.origin + (np.asarray(idx) + 0.5) * self.voxel

    def lookup(self, points: Array) -> NDArray[np.uint8]:
        """States (...,) of points (..., 3); outside the grid reads UNKNOWN."""
        idx, inside = self.index(points)
        out = np.zeros(idx.shape[:-1], dtype=np.uint8)
        i = idx[inside]
        out[inside] = self.states[i[:, 0], i[:, 1], i[:, 2]]
        return out

    def blocked(self, points: Array, unknown: UnknownPolicy = "occupied") -> NDArray[np.bool_]:
        """Whether each point (..., 3) lies in an occupied voxel (or, by `unknown`, an
        unobserved one)."""
        s = self.lookup(points)
        out: NDArray[np.bool_] = s == OCCUPIED
        if unknown == "occupied":
            out |= s == UNKNOWN
        return out

    def clearance(self, unknown: UnknownPolicy = "occupied") -> Array:
        """Distance field (nx, ny, nz) m: a lower bound of the distance from each voxel centre to
        the nearest blocked voxel (0 in and next to blocked voxels; cached). Cells beyond the
        grid count as blocked when `unknown` is "occupied"."""
        if unknown not in self._clearance:
            blocked = self.states == OCCUPIED
            if unknown == "occupied":
                blocked = blocked | (self.states == UNKNOWN)
                blocked = np.pad(blocked, 1, constant_values=True)
            else:
                blocked = np.pad(blocked, 1, constant_values=False)
            if not blocked.any():
                d = np.full(blocked.shape, np.inf)
            else:
                d = ndimage.distance_transform_edt(~blocked) * self.voxel
            d = d[1:-1, 1:-1, 1:-1]
            # centre-to-centre distance -> a lower bound of the distance to the nearest blocked
            # voxel's surface (no point of a voxel lies beyond half its diagonal from its centre)
            self._clearance[unknown] = np.maximum(d - self.voxel * np.sqrt(3) / 2, 0.0)
        return self._clearance[unknown]

    def counts(self) -> dict[str, int]:
        """Number of voxels in each state."""
        pairs = (("unknown", UNKNOWN), ("free", FREE), ("occupied", OCCUPIED))
        return {n: int((self.states == v).sum()) for n, v in pairs}

    # -- persistence ---------------------------------------------------------------------
    def to_bytes(self) -> bytes:
        """Compressed NPZ bytes with the states, origin, voxel size and a format version."""
        buf = io.BytesIO()
        meta = json.dumps({"format": "hyreach-occupancy", "version": FORMAT_VERSION})
        np.savez_compressed(
            buf,
            states=self.states,
            origin=self.origin,
            voxel=np.float64(self.voxel),
            meta=np.array(meta),
        )
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> OccupancyGrid:
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if (
                    meta.get("format") != "hyreach-occupancy"
                    or meta.get("version") != FORMAT_VERSION
                ):
                    raise ConfigError(
                        f"not a HyReach occupancy grid (version {FORMAT_VERSION}): {meta}"
                    )
                return cls(z["states"], z["origin"], float(z["voxel"]))
        except (OSError, KeyError, ValueError) as exc:
            raise ConfigError(f"could not read occupancy grid: {exc}") from exc

    def save(self, path: str | Path) -> Path:
        """Write the grid atomically to `path` (.npz)."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_bytes(self.to_bytes())
        tmp.replace(p)
        return p

    @classmethod
    def load(cls, path: str | Path) -> OccupancyGrid:
        p = Path(path)
        if not p.exists():
            raise ConfigError(f"occupancy grid file not found: {p}")
        try:
            return cls.from_bytes(p.read_bytes())
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
