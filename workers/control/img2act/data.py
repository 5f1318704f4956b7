"""Img2Act data: the collection sweep (`workers.control.sweep`) replayed in one scene, storing
the tip-camera image at every settled sample.

Arrays (N rows): `index` (N,) sweep index; `applied` (N, 9) rad/kPa; `rgb` (N, H, W, 3) uint8,
downsampled from the camera's 240x320 by area averaging (`STORE_HW`, 120x160, by default; the
network downsamples further); `T_sensed` (N, 4, 4) the tip pose sensor reading (kept for
analysis, never a network input); `settled`, `contact` (N,) bool (contact from truth, only to
discard samples). Chunked and resumable as `workers.control.collect`: `<out>/chunks/` holds one
`.npz` per `chunk` rows, `<out>/sweep.json` the sweep and scene they belong to, and the merge
writes `<out>/images.npz` with its metadata `<out>/images.json`.

The scene instance is reset at every chunk with seed `scene_seed + chunk number`, so the data
covers the scenes' jitter (objects move by up to 1.5 cm between instances) and every chunk
starts from the home posture.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

import cv2
import numpy as np

from hyreach.errors import ConfigError
from workers.control.sweep import SweepSpec

IMAGE_HW = (60, 80)  # the network's default input (h, w)
STORE_HW = (120, 160)  # what collection stores (h, w)
FIELDS = ("index", "applied", "rgb", "T_sensed", "settled", "contact")
SCENES = ("open", "obstacle", "holes", "clutter")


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
        """(N,) settled and contact-free rows."""
        return self.settled & ~self.contact

    def subset(self, mask: np.ndarray) -> ImageDataset:
        return ImageDataset(**{f: getattr(self, f)[mask] for f in FIELDS})


def downsample(rgb: np.ndarray, hw: tuple[int, int] = IMAGE_HW) -> np.ndarray:
    """(H, W, 3) uint8 camera frame -> (h, w, 3) uint8 by area averaging."""
    rgb = np.asarray(rgb)
    if rgb.shape[:2] == tuple(hw):
        return np.ascontiguousarray(rgb)
    return np.ascontiguousarray(cv2.resize(rgb, (hw[1], hw[0]), interpolation=cv2.INTER_AREA))


def background_share(rgb: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N,) share of pixels that are the renderer's empty background
    (near-white, colourless): a view of nothing, which says nothing about the tip pose. An
    image-only measure (no simulator truth)."""
    x = np.asarray(rgb)
    lo, hi = x.min(axis=-1), x.max(axis=-1)
    return ((lo > 235) & (hi.astype(np.int16) - lo < 10)).mean(axis=(1, 2))


def downsample_batch(rgb: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, h, w, 3) uint8."""
    if rgb.shape[1:3] == tuple(hw):
        return rgb
    return np.stack([downsample(x, hw) for x in rgb]) if len(rgb) else rgb[:, : hw[0], : hw[1]]


def _write_spec(out: Path, spec: SweepSpec, scene: str, chunk: int, hw: tuple[int, int]) -> None:
    path = out / "sweep.json"
    data = {"sweep": json.loads(spec.model_dump_json()), "scene": scene, "chunk": chunk}
    data["hw"] = list(hw)
    if path.exists():
        old = json.loads(path.read_text())
        if any(old.get(k) != data[k] for k in data):
            raise ConfigError(
                f"{out} holds images of a different sweep, scene, chunk size or resolution; "
                "use another --out folder"
            )
        return
    path.write_text(json.dumps(data, indent=2) + "\n")


def collect_images(
    spec: SweepSpec,
    out: str | Path,
    scene: str,
    chunk: int = 100,
    log: TextIO = sys.stdout,
    backend: Any = None,
    hw: tuple[int, int] = STORE_HW,
    start: int = 0,
    stop: int | None = None,
    scene_seed: int = 0,
) -> Path:
    """Collect sweep rows [start, stop) with their tip images into `out`/chunks, then merge
    every chunk there into `out`/images.npz (returned). Existing chunks are skipped, so an
    interrupted run resumes and disjoint ranges can run in separate processes."""
    out = Path(out)
    stop = spec.n_samples if stop is None else min(stop, spec.n_samples)
    if chunk <= 0 or start < 0 or start % chunk:
        raise ConfigError(f"start ({start}) must be a non-negative multiple of chunk ({chunk})")
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    _write_spec(out, spec, scene, chunk, hw)
    todo = [s for s in range(start, stop, chunk) if not _chunk_path(out, s).exists()]
    if todo:
        _collect_chunks(spec, out, scene, chunk, todo, stop, log, backend, hw, scene_seed)
    return merge_images(out)


def _chunk_path(out: Path, start: int) -> Path:
    return out / "chunks" / f"chunk_{start:05d}.npz"


def _collect_chunks(
    spec: SweepSpec,
    out: Path,
    scene: str,
    chunk: int,
    todo: list[int],
    stop: int,
    log: TextIO,
    backend: Any,
    hw: tuple[int, int],
    scene_seed: int,
) -> None:
    from sim_backend.pybullet.backend import PyBulletArm

    U = spec.actuations
    arm: Any = backend if backend is not None else PyBulletArm()
    t0, done = time.perf_counter(), 0
    try:
        for s in todo:
            arm.reset(scene, seed=scene_seed + s // chunk)
            rows = range(s, min(s + chunk, stop))
            cols: dict[str, list[Any]] = {f: [] for f in FIELDS}
            for i in rows:
                rep = arm.actuate(U[i])
                c = arm.truth.contacts()  # truth: only to discard samples
                vals = (
                    i,
                    rep.applied,
                    downsample(arm.capture().rgb, hw),
                    rep.pose.T_world_tip,
                    rep.settled,
                    bool(c.rigid or c.soft),
                )
                for f, v in zip(FIELDS, vals, strict=True):
                    cols[f].append(v)
            tmp = _chunk_path(out, s).with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez_compressed(tmp, **{f: np.asarray(v) for f, v in cols.items()})  # type: ignore[arg-type]
            tmp.replace(_chunk_path(out, s))
            done += len(rows)
            rate = done / (time.perf_counter() - t0) * 60.0
            print(
                f"[img2act collect {scene}] chunk {s} done ({done} rows this run, "
                f"{rate:.0f} samples/min, contact {sum(cols['contact'])}/{len(rows)})",
                file=log,
                flush=True,
            )
    finally:
        if backend is None:
            arm.close()
    with (out / "rates.jsonl").open("a") as rates:
        rates.write(
            json.dumps({"rows": done, "seconds": round(time.perf_counter() - t0, 2)}) + "\n"
        )


def merge_images(out: str | Path) -> Path:
    """Merge `out`/chunks into `out`/images.npz (+ images.json metadata); returns the npz."""
    out = Path(out)
    paths = sorted((out / "chunks").glob("chunk_*[0-9].npz"))
    if not paths:
        raise ConfigError(f"no image chunks under {out}/chunks; collect first")
    parts = [_load(p) for p in paths]
    merged = ImageDataset(**{f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS})
    spec = json.loads((out / "sweep.json").read_text())
    runs = (
        [json.loads(x) for x in (out / "rates.jsonl").read_text().splitlines() if x.strip()]
        if (out / "rates.jsonl").exists()
        else []
    )
    secs = sum(r["seconds"] for r in runs)
    meta = spec | {
        "kind": "hyreach img2act image dataset",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "n_samples": len(merged),
        "n_usable": int(merged.usable().sum()),
        "n_contact": int(merged.contact.sum()),
        "samples_per_min_per_process": round(sum(r["rows"] for r in runs) / secs * 60, 1)
        if secs > 0
        else None,
        "contact_source": "simulator truth, used only to discard samples",
    }
    dest = out / "images.npz"
    tmp = out / f"images.{os.getpid()}.tmp.npz"
    np.savez_compressed(tmp, **{f: getattr(merged, f) for f in FIELDS})
    tmp.replace(dest)
    (out / "images.json").write_text(json.dumps(meta, indent=2) + "\n")
    return dest


def _load(path: Path) -> ImageDataset:
    with np.load(path) as z:
        missing = [f for f in FIELDS if f not in z]
        if missing:
            raise ConfigError(f"image dataset {path} lacks arrays: {', '.join(missing)}")
        return ImageDataset(**{f: z[f] for f in FIELDS})


INDEX_STRIDE = 100_000  # concat_images: part k's sweep indices are offset by k * this


def concat_images(parts: list[ImageDataset]) -> ImageDataset:
    """Rows of several datasets (e.g. two sweeps of one scene) as one; part k's `index` is
    offset by k * `INDEX_STRIDE` so rows stay distinct."""
    if not parts:
        raise ConfigError("no image datasets given")
    if len({p.rgb.shape[1:] for p in parts}) > 1:
        parts = [ImageDataset(**{f: getattr(p, f) for f in FIELDS}) for p in parts]
        hw = min(p.rgb.shape[1:3] for p in parts)
        for p in parts:
            p.rgb = downsample_batch(p.rgb, hw)
    cols = {f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS}
    cols["index"] = np.concatenate([p.index + k * INDEX_STRIDE for k, p in enumerate(parts)])
    return ImageDataset(**cols)


def load_images(path: str | Path) -> ImageDataset:
    """Read `images.npz` (or the folder holding it); `ConfigError` naming what is wrong."""
    path = Path(path)
    if path.is_dir():
        path = path / "images.npz"
    if not path.exists():
        raise ConfigError(f"image dataset {path} not found; run `hyreach img2act collect` first")
    try:
        return _load(path)
    except (OSError, ValueError) as e:
        raise ConfigError(f"image dataset {path} is not a readable .npz: {e}") from e


def load_meta(path: str | Path) -> dict[str, Any]:
    """The metadata next to an image dataset ({} when absent)."""
    path = Path(path)
    meta = (path if path.is_dir() else path.parent) / "images.json"
    return json.loads(meta.read_text()) if meta.exists() else {}
