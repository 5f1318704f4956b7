"""Img2Act data: the collection sweep (`workers.control.sweep`) replayed in one scene, storing
the tip-camera image at every settled sample.

Arrays (N rows): `index` (N,) sweep index; `applied` (N, 9) rad/kPa; `rgb` (N, H, W, 3) uint8,
downsampled from the camera's 240x320 with area averaging (default 60x80); `T_sensed`
(N, 4, 4) the tip pose sensor reading; `settled`, `contact` (N,) bool (contact from truth, to
discard samples only). Chunked and resumable as `workers.control.collect`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import cv2
import numpy as np

from hyreach.errors import ConfigError
from workers.control.sweep import SweepSpec

IMAGE_HW = (60, 80)
FIELDS = ("index", "applied", "rgb", "T_sensed", "settled", "contact")


@dataclass
class ImageDataset:
    index: np.ndarray
    applied: np.ndarray
    rgb: np.ndarray
    T_sensed: np.ndarray
    settled: np.ndarray
    contact: np.ndarray

    def __len__(self) -> int:
        return len(self.index)

    def usable(self) -> np.ndarray:
        return self.settled & ~self.contact

    def subset(self, mask: np.ndarray) -> ImageDataset:
        return ImageDataset(**{f: getattr(self, f)[mask] for f in FIELDS})


def downsample(rgb: np.ndarray, hw: tuple[int, int] = IMAGE_HW) -> np.ndarray:
    """(H, W, 3) uint8 camera frame -> (h, w, 3) uint8 by area averaging."""
    return np.ascontiguousarray(cv2.resize(rgb, (hw[1], hw[0]), interpolation=cv2.INTER_AREA))


def collect_images(
    spec: SweepSpec,
    out: str | Path,
    scene: str,
    chunk: int = 128,
    log: TextIO = sys.stdout,
    backend: Any = None,
) -> Path:
    """Collect every sweep row with its tip image into `out`/chunks, then merge into
    `out`/images.npz (returned). Existing chunks are skipped (resumable)."""
    from sim_backend.pybullet.backend import PyBulletArm

    out = Path(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    U = spec.actuations
    arm: Any = backend if backend is not None else PyBulletArm()
    try:
        arm.reset(scene, seed=spec.seed)
        for s in range(0, spec.n_samples, chunk):
            path = out / "chunks" / f"chunk_{s:05d}.npz"
            if path.exists():
                continue
            rows = range(s, min(s + chunk, spec.n_samples))
            cols: dict[str, list[Any]] = {f: [] for f in FIELDS}
            for i in rows:
                rep = arm.actuate(U[i])
                c = arm.truth.contacts()  # truth: only to discard samples
                vals = (
                    i,
                    rep.applied,
                    downsample(arm.capture().rgb),
                    rep.pose.T_world_tip,
                    rep.settled,
                    bool(c.rigid or c.soft),
                )
                for f, v in zip(FIELDS, vals, strict=True):
                    cols[f].append(v)
            tmp = path.with_suffix(".tmp.npz")
            np.savez_compressed(tmp, **{f: np.asarray(v) for f, v in cols.items()})  # type: ignore[arg-type]
            tmp.replace(path)
            print(f"[img2act collect {scene}] {rows.stop}/{spec.n_samples}", file=log, flush=True)
    finally:
        if backend is None:
            arm.close()
    parts = [load_images(p) for p in sorted((out / "chunks").glob("chunk_*[0-9].npz"))]
    merged = ImageDataset(**{f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS})
    dest = out / "images.npz"
    np.savez_compressed(dest, **{f: getattr(merged, f) for f in FIELDS})
    return dest


def load_images(path: str | Path) -> ImageDataset:
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"image dataset {path} not found; collect it first")
    with np.load(path) as z:
        return ImageDataset(**{f: z[f] for f in FIELDS})
