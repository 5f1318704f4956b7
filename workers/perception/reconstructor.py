"""Reconstructors: views -> world-frame point cloud.

`StereoReconstructor` (the default, and the only one the perception worker serves) uses the RGB
images and the camera poses the robot knows, nothing else. `OracleReconstructor` reads the
simulator's depth buffer: an upper bound for ablations, never chosen by default.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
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


@dataclass
class StereoReconstructor:
    """Multi-view stereo with known poses: semi-global matching on each view's best partners
    (rectified by a common rotation), pair agreement, cross-view geometric consistency, voxel
    merge and statistical outlier removal."""

    settings: StereoSettings = field(default_factory=StereoSettings)
    partners: int = 4
    min_consistent: int = 2
    merge_voxel: float = 0.003
    threads: int = 2
    name: str = "stereo"
    timings: dict[str, float] = field(default_factory=dict)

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

        def one(p: tuple[int, int]) -> PairDepth:
            return pair_depth(views[p[0]], views[p[1]], p[0], p[1], self.settings)

        with ThreadPoolExecutor(max_workers=self.threads) as pool:
            results = list(pool.map(one, pairs))
        t1 = time.perf_counter()
        shape = views[0].rgb.shape[:2]
        depths, agreement = [], []
        for i in range(len(views)):
            d, n = fuse_pairs(shape, [r for r in results if r.ref == i])
            depths.append(d)
            agreement.append(n)
        cloud = fuse_views(views, depths, agreement, self.min_consistent)
        t2 = time.perf_counter()
        cloud = clean(cloud, self.merge_voxel)
        t3 = time.perf_counter()
        self.timings = {
            "matching_s": t1 - t0,
            "fusion_s": t2 - t1,
            "cleaning_s": t3 - t2,
            "pairs": float(len(pairs)),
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
