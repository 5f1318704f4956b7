"""Data collection on the simulated arm, by the paper's procedure: drive the arm through the
sweep (`workers.control.sweep`), let it settle, record the sensed tip pose, the applied
actuation and the joint readings.

Resumable: rows are written in chunks (`<out>/chunks/chunk_<start>.npz`, `chunk` rows each);
a chunk that exists is skipped, so an interrupted run picks up where it stopped, and disjoint
index ranges can be collected by separate processes and merged with `merge_chunks`.

The scene is `open` by default: the goal objects sit beyond most of the swept workspace, and any
sample in which the arm touches something (read from the simulator's truth, the only use of
truth here) is kept but flagged `contact`, and left out of training.
"""

from __future__ import annotations

import json
import os
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from hyreach.errors import ConfigError
from workers.control.dataset import PoseActDataset, load_dataset, save_dataset
from workers.control.sweep import SweepSpec

CHUNK = 100


def _chunk_path(out: Path, start: int) -> Path:
    return out / "chunks" / f"chunk_{start:05d}.npz"


def collect_range(
    spec: SweepSpec,
    out: str | Path,
    start: int = 0,
    stop: int | None = None,
    scene: str = "open",
    chunk: int = CHUNK,
    log: TextIO = sys.stdout,
    backend: Any = None,
) -> int:
    """Collect sweep rows [start, stop) into chunk files under `out`; returns rows collected
    now (existing chunks are skipped). `backend` defaults to a fresh PyBullet hybrid arm; any
    backend offering `truth.contacts()` works (it is closed only if created here)."""
    from sim_backend.pybullet.backend import PyBulletArm

    out = Path(out)
    stop = spec.n_samples if stop is None else min(stop, spec.n_samples)
    if start % chunk:
        raise ConfigError(f"start ({start}) must be a multiple of the chunk size ({chunk})")
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    _write_spec(out, spec, scene, chunk)
    todo = [s for s in range(start, stop, chunk) if not _chunk_path(out, s).exists()]
    if not todo:
        return 0
    arm = backend if backend is not None else PyBulletArm()
    U = spec.actuations
    done, t0 = 0, time.perf_counter()
    try:
        arm.reset(scene, seed=start)
        for s in todo:
            rows = range(s, min(s + chunk, stop))
            ds = _collect_rows(arm, U, rows)
            tmp = _chunk_path(out, s).with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez_compressed(tmp, **ds.arrays())  # type: ignore[arg-type]
            tmp.replace(_chunk_path(out, s))
            done += len(rows)
            rate = done / (time.perf_counter() - t0) * 60.0
            left = sum(min(c + chunk, stop) - c for c in todo) - done
            print(
                f"[collect {start}-{stop}] {done}/{done + left} rows this run, chunk {s} done, "
                f"{rate:.0f} samples/min, eta {left / max(rate, 1e-9):.1f} min, "
                f"contact {int(ds.contact.sum())}/{len(rows)}",
                file=log,
                flush=True,
            )
    finally:
        if backend is None:
            arm.close()
    elapsed = time.perf_counter() - t0
    _append_rate(out, start, done, elapsed)
    return done


def _collect_rows(arm: Any, U: np.ndarray, rows: range) -> PoseActDataset:
    n = len(rows)
    req, app = np.empty((n, 9)), np.empty((n, 9))
    joints, T = np.empty((n, 6)), np.empty((n, 4, 4))
    settled, contact = np.zeros(n, bool), np.zeros(n, bool)
    for k, i in enumerate(rows):
        rep = arm.actuate(U[i])
        req[k], app[k] = rep.requested, rep.applied
        joints[k] = arm.joint_state().positions
        T[k] = rep.pose.T_world_tip  # the tip pose sensor (noisy), as the paper records
        settled[k] = rep.settled
        c = arm.truth.contacts()  # simulator truth: only to flag samples, never a label
        contact[k] = bool(c.rigid or c.soft)
    return PoseActDataset(np.asarray(rows), req, app, joints, T, settled, contact)


def _write_spec(out: Path, spec: SweepSpec, scene: str, chunk: int) -> None:
    path = out / "sweep.json"
    data = {"sweep": spec.model_dump(), "scene": scene, "chunk": chunk}
    if path.exists():
        old = json.loads(path.read_text())
        if old["sweep"] != json.loads(json.dumps(data["sweep"])) or old["scene"] != scene:
            raise ConfigError(
                f"{out} holds chunks of a different sweep or scene; use another --out folder"
            )
        return
    path.write_text(json.dumps(data, indent=2) + "\n")


def _append_rate(out: Path, start: int, rows: int, seconds: float) -> None:
    with (out / "rates.jsonl").open("a") as f:
        f.write(json.dumps({"start": start, "rows": rows, "seconds": round(seconds, 2)}) + "\n")


def collection_rate(out: str | Path) -> float:
    """Samples per minute per process, over every run logged in `out/rates.jsonl`."""
    path = Path(out) / "rates.jsonl"
    if not path.exists():
        return float("nan")
    runs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    rows = sum(r["rows"] for r in runs)
    secs = sum(r["seconds"] for r in runs)
    return rows / secs * 60.0 if secs > 0 else float("nan")


def merge_chunks(out: str | Path, dest: str | Path | None = None) -> Path:
    """Merge every chunk under `out` into one dataset (`dest`, default `out/dataset.npz`) with
    its metadata (arm description, sweep ranges, seed, date, count, collection rate)."""
    from hyreach.arm_description import DEFAULT_ARM

    out = Path(out)
    spec_data = json.loads((out / "sweep.json").read_text())
    parts = [_load_chunk(p) for p in sorted((out / "chunks").glob("chunk_*[0-9].npz"))]
    spec = SweepSpec(**spec_data["sweep"])
    lo, hi = spec.bounds()
    meta = {
        "kind": "hyreach pose2act dataset",
        "scene": spec_data["scene"],
        "backend": "pybullet",
        "sweep": spec_data["sweep"],
        "actuation_lower": lo.tolist(),
        "actuation_upper": hi.tolist(),
        "arm": DEFAULT_ARM.model_dump(mode="json"),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "samples_per_min_per_process": round(collection_rate(out), 1),
        "pose_source": "tip pose sensor (noisy), after settling",
        "contact_source": "simulator truth, used only to discard samples",
    }
    ds = PoseActDataset.concat(parts, meta)
    return save_dataset(ds, dest or out / "dataset.npz")


def _load_chunk(path: Path) -> PoseActDataset:
    with np.load(path) as z:
        return PoseActDataset(**{k: z[k] for k in z.files})


__all__ = ["collect_range", "collection_rate", "load_dataset", "merge_chunks"]
