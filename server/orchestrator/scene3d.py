"""The job's 3-D picture for the operator page: what the robot built and planned, packed as one
compact binary artifact `scene3d.bin` (rewritten as the reach goes on).

The layout ("HRS1"): 4 magic bytes, a little-endian uint32 header length, the UTF-8 JSON
header (space-padded to a multiple of 4 bytes), then the arrays, each at a 4-byte-aligned
offset from the end of the header, little-endian, row-major. The header is
`{"version": 1, "meta": {...}, "arrays": {name: {"dtype", "shape", "offset"}}}` with dtype one
of "f4", "u2", "u1". All positions are world metres; voxels are (i, j, k) indices of the grid
whose `origin` (m, the corner of voxel 0) and `voxel` (m) the meta gives.

Arrays (each present once its stage ran): `cloud_xyz` (N, 3) f4 and `cloud_rgb` (N, 3) u1
(at most `MAX_POINTS`, an even subsample), `occupied` (M, 3) u2, `unknown` (U, 3) u2 (at most
`MAX_UNKNOWN`; meta `unknown_total` counts all), `cameras` (V, 3) f4 (where each view was
taken), `candidates` (C, 6) f4 (goal position, unit approach), `planned_tip` (K, 3) f4,
`backbone` (W, B, 3) f4 at W of the followed plan's waypoints with `backbone_soft` (B,) u1
(1 on the soft segment), `executed_tip` (E, 3) f4. Meta: `grid` {origin, voxel, shape},
`target` {label, position, radius}, `unknown_total`, `stage`."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hyreach.arm_description import DEFAULT_ARM
from hyreach.backbone import backbone_points
from hyreach.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid
from hyreach.se3 import Array
from hyreach.state import CameraView
from server.orchestrator.context import JobContext
from workers.perception.cloud import PointCloud
from workers.perception.messages import DetectionReply

MAGIC = b"HRS1"
NAME, MIME = "scene3d.bin", "application/octet-stream"
MAX_POINTS = 40_000
MAX_UNKNOWN = 30_000
BACKBONE_POSES = 6  # waypoints of the followed plan whose whole backbone is drawn
_DTYPES: dict[str, np.dtype[Any]] = {
    "f4": np.dtype("<f4"),
    "u2": np.dtype("<u2"),
    "u1": np.dtype("u1"),
}


def _even(n: int, most: int) -> np.ndarray:
    """Indices of an even subsample of at most `most` of `n` items (all when n <= most)."""
    if n <= most:
        return np.arange(n)
    return np.linspace(0, n - 1, most).round().astype(np.int64)


@dataclass
class Scene3D:
    """The parts so far; `encode()` packs them."""

    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def reconstruction(
        self, cloud: PointCloud, grid: OccupancyGrid, views: list[CameraView]
    ) -> None:
        """The cloud, the grid's occupied and unknown voxels, and the view positions."""
        keep = _even(len(cloud.points), MAX_POINTS)
        self.arrays["cloud_xyz"] = cloud.points[keep].astype("<f4")
        self.arrays["cloud_rgb"] = cloud.colors[keep].astype("u1")
        self.arrays["occupied"] = np.argwhere(grid.states == OCCUPIED).astype("<u2")
        unknown = np.argwhere(grid.states == UNKNOWN)
        self.arrays["unknown"] = unknown[_even(len(unknown), MAX_UNKNOWN)].astype("<u2")
        self.arrays["cameras"] = np.array(
            [v.T_world_cam[:3, 3] for v in views], dtype="<f4"
        ).reshape(-1, 3)
        self.meta["grid"] = {
            "origin": [float(x) for x in grid.origin],
            "voxel": float(grid.voxel),
            "shape": [int(x) for x in grid.states.shape],
        }
        self.meta["unknown_total"] = len(unknown)
        self.meta["stage"] = "reconstruction"

    def detection(self, rep: DetectionReply) -> None:
        """The located goal and its approach candidates (stand-off and touch)."""
        if rep.target is None:
            return
        t = rep.target
        self.meta["target"] = {
            "label": t.label,
            "position": [float(x) for x in t.position],
            "radius": float(t.radius),
        }
        cands = [*rep.candidates, *rep.touch]
        self.arrays["candidates"] = np.array(
            [[*c.position, *c.approach] for c in cands], dtype="<f4"
        ).reshape(-1, 6)
        self.meta["stage"] = "detection"

    def plan(self, waypoints: Array, tip_poses: Array) -> None:
        """The followed plan: its tip path (K, 3) and the backbone at a few of its waypoints
        (`waypoints` (K, 9) rad and kPa, model kinematics)."""
        self.arrays["planned_tip"] = np.asarray(tip_poses, float)[:, :3, 3].astype("<f4")
        pick = _even(len(waypoints), BACKBONE_POSES)
        bb = backbone_points(np.asarray(waypoints, float)[pick], DEFAULT_ARM)
        self.arrays["backbone"] = bb.points.astype("<f4")
        self.arrays["backbone_soft"] = bb.is_soft.astype("u1")
        self.arrays.pop("executed_tip", None)
        self.meta["stage"] = "plan"

    def executed(self, tips: Array) -> None:
        """The sensed tip positions (E, 3) m along the execution."""
        self.arrays["executed_tip"] = np.asarray(tips, float).reshape(-1, 3).astype("<f4")
        self.meta["stage"] = "execution"

    def encode(self) -> bytes:
        specs: dict[str, dict[str, Any]] = {}
        blobs: list[bytes] = []
        offset = 0
        for name, arr in self.arrays.items():
            code = next(k for k, d in _DTYPES.items() if d == arr.dtype)
            raw = np.ascontiguousarray(arr).tobytes()
            specs[name] = {"dtype": code, "shape": list(arr.shape), "offset": offset}
            pad = -len(raw) % 4
            blobs.append(raw + b"\0" * pad)
            offset += len(raw) + pad
        header = json.dumps({"version": 1, "meta": self.meta, "arrays": specs}).encode()
        header += b" " * (-len(header) % 4)
        return MAGIC + struct.pack("<I", len(header)) + header + b"".join(blobs)


def publish(ctx: JobContext, model: Scene3D) -> None:
    """Store the picture as artifact `scene3d.bin` and announce it (stage in the event)."""
    ctx.store.put_artifact(ctx.job_id, NAME, MIME, model.encode())
    ctx.emit(
        "artifact",
        name=NAME,
        artifact=f"/reach/{ctx.job_id}/artifacts/{NAME}",
        stage=model.meta.get("stage"),
    )


def decode(data: bytes) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The meta and the arrays of an encoded `Scene3D` (what the page's reader does)."""
    if data[:4] != MAGIC:
        raise ValueError(f"not a scene3d artifact (magic {data[:4]!r})")
    (n,) = struct.unpack("<I", data[4:8])
    head = json.loads(data[8 : 8 + n])
    base = 8 + n
    arrays = {}
    for name, spec in head["arrays"].items():
        dt = _DTYPES[spec["dtype"]]
        count = int(np.prod(spec["shape"]))
        start = base + spec["offset"]
        arr = np.frombuffer(data, dt, count, start).reshape(spec["shape"])
        arrays[name] = arr
    return head["meta"], arrays
