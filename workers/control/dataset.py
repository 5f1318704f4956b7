"""The collected dataset: one row per settled actuation, stored as `.npz` + JSON metadata.

Arrays (N rows):
    index      (N,)    int     position in the sweep
    requested  (N, 9)  float   the sweep actuation sent (rad, kPa)
    applied    (N, 9)  float   what the backend applied after its safety clipping
    joints     (N, 6)  float   measured joint angles after settling (rad)
    T_sensed   (N, 4, 4) float the tip pose sensor's reading after settling, T_world_tip (m)
    settled    (N,)    bool    the arm settled within the backend's step budget
    contact    (N,)    bool    the arm touched something (from the simulator's truth: used only
                               to discard samples, never as an input or label)

The metadata (`<stem>.json`) holds the arm description, the sweep spec (ranges, seed), the
scene, the date, the sample count and the collection rate.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hyreach.errors import ConfigError
from hyreach.se3 import Array

FIELDS = ("index", "requested", "applied", "joints", "T_sensed", "settled", "contact")


@dataclass
class PoseActDataset:
    """Rows of (actuation, settled sensed tip pose); see the module docstring for shapes."""

    index: np.ndarray
    requested: Array
    applied: Array
    joints: Array
    T_sensed: Array
    settled: np.ndarray
    contact: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.index)

    def usable(self) -> np.ndarray:
        """Mask (N,) of rows fit for training: settled and free of contact."""
        return self.settled & ~self.contact

    def subset(self, mask: np.ndarray) -> PoseActDataset:
        rows = {f: getattr(self, f)[mask] for f in FIELDS}
        return PoseActDataset(**rows, meta=dict(self.meta))

    def arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in FIELDS}

    @classmethod
    def concat(cls, parts: list[PoseActDataset], meta: dict[str, Any]) -> PoseActDataset:
        """Rows of `parts` merged and sorted by sweep index (duplicates dropped)."""
        if not parts:
            raise ConfigError("no dataset chunks to merge")
        cat = {f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS}
        _, keep = np.unique(cat["index"], return_index=True)
        return cls(**{f: v[keep] for f, v in cat.items()}, meta=meta)


def save_dataset(ds: PoseActDataset, path: str | Path) -> Path:
    """Write `path` (.npz) and its metadata next to it (same stem, .json); returns the npz."""
    path = Path(path).with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, **ds.arrays())  # type: ignore[arg-type]
    tmp.replace(path)
    meta = dict(ds.meta) | {"n_samples": len(ds), "n_usable": int(ds.usable().sum())}
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return path


def load_dataset(path: str | Path) -> PoseActDataset:
    """Read a dataset written by `save_dataset`; raises `ConfigError` naming what is missing."""
    path = Path(path).with_suffix(".npz")
    if not path.exists():
        raise ConfigError(f"dataset {path} not found; run `hyreach collect` first")
    with np.load(path) as z:
        missing = [f for f in FIELDS if f not in z]
        if missing:
            raise ConfigError(f"dataset {path} lacks arrays: {', '.join(missing)}")
        arrays = {f: z[f] for f in FIELDS}
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    return PoseActDataset(**arrays, meta=meta)
