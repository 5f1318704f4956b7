"""Reconstructors: views -> world-frame point cloud.

`StereoReconstructor` (the default, and the only one the perception worker serves) uses the RGB
images and the camera poses the robot knows, nothing else. `OracleReconstructor` reads the
simulator's depth buffer: an upper bound for ablations, never chosen by default.
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from hyreach.arm_description import DEFAULT_ARM
from hyreach.errors import ConfigError
from hyreach.state import CameraView
from sim_backend.protocol import SimulatorTruth
from workers.perception.cloud import PointCloud
from workers.perception.fusion import backproject, clean, fuse_pairs, fuse_views
from workers.perception.stereo import PairDepth, StereoSettings, pair_depth, pair_graph

DEFAULT_RECONSTRUCTOR = "stereo"


class Reconstructor(Protocol):
    """`reconstruct(views)` -> a cloud in the world frame (m) with colours and confidence."""

    name: str
    timings: dict[str, float]

    def reconstruct(self, views: list[CameraView]) -> PointCloud: ...


def view_key(view: CameraView) -> bytes:
    """A digest of what a view's stereo depends on: its image, camera pose and intrinsics."""
    h = hashlib.blake2b(digest_size=16)
    for a in (view.rgb, view.T_world_cam, view.K):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.digest()


class PairCache:
    """The depth of stereo pairs already matched, by the two views' digests and the stereo
    settings, least recently used first out (at most `size` pairs: about 0.3 MB each at
    320 x 240). A round of new views then matches only the pairs it has not seen; the result is
    the same as matching again (matching is deterministic). Thread-safe."""

    def __init__(self, size: int = 256) -> None:
        self.size = size
        self._pairs: OrderedDict[tuple[bytes, bytes, str], PairDepth] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: tuple[bytes, bytes, str]) -> PairDepth | None:
        with self._lock:
            got = self._pairs.get(key)
            if got is not None:
                self._pairs.move_to_end(key)
            return got

    def put(self, key: tuple[bytes, bytes, str], value: PairDepth) -> None:
        with self._lock:
            self._pairs[key] = value
            self._pairs.move_to_end(key)
            while len(self._pairs) > self.size:
                self._pairs.popitem(last=False)


@dataclass
class StereoReconstructor:
    """Multi-view stereo with known poses: semi-global matching on each view's best partners
    (rectified by a common rotation), pair agreement, cross-view geometric consistency without
    each view's fattened fringe (`fusion.fattened_fringe`: at most `edge_radius` px from depth
    jumps of `edge_jump`, relative, through image gradients below `edge_gradient` grey levels per
    px), voxel merge and statistical outlier removal."""

    settings: StereoSettings = field(default_factory=StereoSettings)
    partners: int = 4
    min_consistent: int = 2
    edge_radius: int = 10
    edge_jump: float = 0.05
    edge_gradient: float = 6.0
    merge_voxel: float = 0.003
    threads: int = 2
    name: str = "stereo"
    timings: dict[str, float] = field(default_factory=dict)
    cache: PairCache | None = None  # pairs matched in earlier requests (the worker's)

    def reconstruct(self, views: list[CameraView]) -> PointCloud:
        if len(views) < 2:
            raise ConfigError("stereo reconstruction needs at least two views")
        t0 = time.perf_counter()
        pairs = pair_graph(views, self.settings, self.partners)
        if not pairs:
            raise ConfigError(
                "no stereo pairs: views need baselines of "
                f"{self.settings.min_baseline}-{self.settings.max_baseline} m"
            )

        keys = [view_key(v) for v in views] if self.cache is not None else []
        tag = repr(self.settings)
        reused = 0

        def one(p: tuple[int, int]) -> PairDepth:
            nonlocal reused
            if self.cache is None:
                return pair_depth(views[p[0]], views[p[1]], p[0], p[1], self.settings)
            key = (keys[p[0]], keys[p[1]], tag)
            got = self.cache.get(key)
            if got is not None:
                reused += 1
                return replace(got, ref=p[0], other=p[1])  # this request's view indices
            got = pair_depth(views[p[0]], views[p[1]], p[0], p[1], self.settings)
            self.cache.put(key, got)
            return got

        with ThreadPoolExecutor(max_workers=self.threads) as pool:
            results = list(pool.map(one, pairs))
        t1 = time.perf_counter()
        shape = views[0].rgb.shape[:2]
        depths, agreement = [], []
        for i in range(len(views)):
            d, n = fuse_pairs(shape, [r for r in results if r.ref == i])
            depths.append(d)
            agreement.append(n)
        cloud = fuse_views(
            views,
            depths,
            agreement,
            self.min_consistent,
            edge_radius=self.edge_radius,
            edge_jump=self.edge_jump,
            edge_gradient=self.edge_gradient,
        )
        t2 = time.perf_counter()
        cloud = clean(cloud, self.merge_voxel)
        t3 = time.perf_counter()
        self.timings = {
            "matching_s": t1 - t0,
            "fusion_s": t2 - t1,
            "cleaning_s": t3 - t2,
            "pairs": float(len(pairs)),
            "pairs_reused": float(reused),
        }
        return cloud


@dataclass
class OracleReconstructor:
    """ABLATION ONLY: back-projects the simulator's depth buffer rendered at each view's camera
    pose. It needs `SimulatorTruth`, which a real robot does not have."""

    truth: SimulatorTruth
    merge_voxel: float = 0.003
    stride: int = 2
    far: float = DEFAULT_ARM.camera.far
    name: str = "oracle"
    timings: dict[str, float] = field(default_factory=dict)

    def reconstruct(self, views: list[CameraView]) -> PointCloud:
        t0 = time.perf_counter()
        clouds = []
        for v in views:
            frame = self.truth.render(v.T_world_cam)  # type: ignore[attr-defined]
            depth = np.asarray(frame.depth, dtype=float)
            depth[depth >= 0.999 * self.far] = np.nan  # the far plane: no surface there
            pts = backproject(v, np.nan_to_num(depth))
            ok = np.zeros(depth.shape, dtype=bool)
            ok[:: self.stride, :: self.stride] = True
            ok &= np.isfinite(depth)
            n = int(ok.sum())
            clouds.append(PointCloud(pts[ok], v.rgb[ok], np.ones(n, np.float32)))
        cloud = clean(PointCloud.concatenate(clouds), self.merge_voxel)
        self.timings = {"render_s": time.perf_counter() - t0}
        return cloud


def make_reconstructor(
    name: str = DEFAULT_RECONSTRUCTOR, truth: SimulatorTruth | None = None
) -> Reconstructor:
    """The named reconstructor; "oracle" needs the simulator's `truth` (ablations only)."""
    if name == "stereo":
        return StereoReconstructor()
    if name == "oracle":
        if truth is None:
            raise ConfigError("the oracle reconstructor needs the simulator's truth (ablation)")
        return OracleReconstructor(truth)
    raise ConfigError(f"unknown reconstructor {name!r}; choose stereo or oracle (ablation)")
