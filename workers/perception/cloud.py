"""Coloured point clouds with per-point confidence, in the world frame (metres)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hyreach.errors import ConfigError
from hyreach.se3 import Array


@dataclass
class PointCloud:
    """`points` (N, 3) m world frame, `colors` (N, 3) uint8 RGB, `confidence` (N,) in [0, 1]."""

    points: Array
    colors: np.ndarray  # (N, 3) uint8
    confidence: np.ndarray  # (N,) float32

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=float).reshape(-1, 3)
        self.colors = np.asarray(self.colors, dtype=np.uint8).reshape(-1, 3)
        self.confidence = np.asarray(self.confidence, dtype=np.float32).reshape(-1)
        n = len(self.points)
        if len(self.colors) != n or len(self.confidence) != n:
            raise ConfigError(
                f"cloud arrays disagree: {n} points, {len(self.colors)} colours, "
                f"{len(self.confidence)} confidences"
            )

    def __len__(self) -> int:
        return len(self.points)

    @classmethod
    def empty(cls) -> PointCloud:
        return cls(np.zeros((0, 3)), np.zeros((0, 3), np.uint8), np.zeros(0, np.float32))

    def select(self, mask: NDArray[np.bool_] | NDArray[np.intp]) -> PointCloud:
        return PointCloud(self.points[mask], self.colors[mask], self.confidence[mask])

    @classmethod
    def concatenate(cls, clouds: list[PointCloud]) -> PointCloud:
        if not clouds:
            return cls.empty()
        return cls(
            np.concatenate([c.points for c in clouds]),
            np.concatenate([c.colors for c in clouds]),
            np.concatenate([c.confidence for c in clouds]),
        )

    def save_ply(self, path: str | Path) -> Path:
        """Write an ASCII-free binary PLY (x, y, z float32, r, g, b uint8, confidence float32)."""
        path = Path(path)
        n = len(self)
        header = (
            "ply\nformat binary_little_endian 1.0\n"
            f"element vertex {n}\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            "property float confidence\nend_header\n"
        )
        rec = np.zeros(
            n,
            dtype=[("p", "<f4", 3), ("c", "u1", 3), ("q", "<f4")],
        )
        rec["p"], rec["c"], rec["q"] = self.points, self.colors, self.confidence
        path.write_bytes(header.encode() + rec.tobytes())
        return path
