"""The camera emulator: an image sequence on disk (textured synthetic frames) that
`cv2.VideoCapture("dir/frame_%03d.png")` opens like a device, and a matching OpenCV
FileStorage calibration file. The calibration carries a small radial `k1`, so the driver's
undistortion runs as it would for a real lens (the synthetic frames themselves are not
distorted: this exercises the code path, not the calibration's accuracy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hyreach.arm_description import CameraSpec
from sim_backend.hardware.camera import Intrinsics, save_intrinsics

K1 = -0.05


def write_camera_files(directory: Path, camera: CameraSpec, n_frames: int = 8,
                       seed: int = 0) -> tuple[str, Path]:  # fmt: skip
    """Write `n_frames` PNGs and `calibration.yaml` into `directory`; returns the
    VideoCapture source pattern and the calibration path."""
    import cv2

    directory.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    w, h = camera.width, camera.height
    for i in range(n_frames):
        img = np.full((h, w, 3), (90, 140, 70), np.uint8)  # BGR: a leafy background
        for _ in range(25):
            x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
            r = int(rng.integers(4, max(5, w // 8)))
            color = tuple(int(c) for c in rng.integers(0, 256, 3))
            cv2.circle(img, (x, y), r, color, -1)
        cv2.circle(img, (w // 2 + 3 * i, h // 2), max(6, w // 12), (40, 40, 220), -1)  # a fruit
        cv2.imwrite(str(directory / f"frame_{i:03d}.png"), img)
    intr = Intrinsics(camera.K, np.array([K1, 0.0, 0.0, 0.0, 0.0]), w, h)
    calib = directory / "calibration.yaml"
    save_intrinsics(calib, intr)
    return str(directory / "frame_%03d.png"), calib
