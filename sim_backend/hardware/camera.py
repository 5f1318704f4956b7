"""`OpenCVCamera`: the tip camera through `cv2.VideoCapture`, with intrinsics from an OpenCV
FileStorage calibration file (as written by `cv2.calibrateCamera` tooling)."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hyreach.errors import ConfigError
from hyreach.se3 import Array
from sim_backend.hardware.errors import DeviceConnectionError, DeviceFrameError
from sim_backend.hardware.settings import OpenCVCameraSettings


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole `K` (3, 3) px, distortion coefficients (k1, k2, p1, p2[, k3...]), image size."""

    K: Array
    dist: Array
    width: int
    height: int


def load_intrinsics(path: str | Path) -> Intrinsics:
    """Read `camera_matrix`, `distortion_coefficients`, `image_width`, `image_height` from an
    OpenCV FileStorage file (.yaml/.yml/.json/.xml); raises `ConfigError` naming what is missing."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"camera calibration file {p} not found")
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise ConfigError(f"{p}: not an OpenCV FileStorage file")
        K = fs.getNode("camera_matrix").mat()
        dist = fs.getNode("distortion_coefficients").mat()
        width = fs.getNode("image_width").real()
        height = fs.getNode("image_height").real()
    finally:
        fs.release()
    if K is None or np.asarray(K).shape != (3, 3):
        raise ConfigError(f"{p}: camera_matrix must be a 3x3 matrix")
    if not width or not height:
        raise ConfigError(f"{p}: image_width and image_height are required")
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=float).reshape(-1)
    return Intrinsics(np.asarray(K, dtype=float), d, int(width), int(height))


def save_intrinsics(path: str | Path, intr: Intrinsics) -> None:
    """Write a calibration in the format `load_intrinsics` reads."""
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", intr.width)
    fs.write("image_height", intr.height)
    fs.write("camera_matrix", np.asarray(intr.K, dtype=float))
    fs.write("distortion_coefficients", np.asarray(intr.dist, dtype=float).reshape(1, -1))
    fs.release()


class OpenCVCamera:
    """RGB frames (H, W, 3) uint8, undistorted so that `K` is their exact pinhole model."""

    def __init__(self, settings: OpenCVCameraSettings, size: tuple[int, int]) -> None:
        self.settings = settings
        self.size = size  # (width, height) the arm description expects
        self.intrinsics: Intrinsics | None = None
        self._cap: Any = None
        self._lock = threading.Lock()
        self._fault: str | None = None

    @property
    def K(self) -> Array:
        if self.intrinsics is None:
            raise DeviceConnectionError("the camera is not connected")
        return self.intrinsics.K

    def connect(self) -> None:
        if self._cap is not None:
            return
        intr = load_intrinsics(self.settings.calibration)
        if (intr.width, intr.height) != self.size:
            raise ConfigError(
                f"{self.settings.calibration}: calibrated for {intr.width}x{intr.height} but "
                f"arm.camera is {self.size[0]}x{self.size[1]}; make them agree"
            )
        self.intrinsics = intr
        self._cap = self._open()

    def _open(self) -> Any:
        import cv2

        cap = cv2.VideoCapture(self.settings.source)
        if not cap.isOpened():
            raise DeviceConnectionError(f"cv2.VideoCapture cannot open {self.settings.source!r}")
        return cap

    def read(self) -> Array:
        import cv2

        with self._lock:
            if self._cap is None or self.intrinsics is None:
                raise DeviceConnectionError("the camera is not connected")
            ok, frame = self._cap.read()
            if not ok and self.settings.loop:
                self._cap.release()
                self._cap = self._open()
                ok, frame = self._cap.read()
            if not ok or frame is None:
                self._fault = f"camera {self.settings.source!r} returned no frame"
                raise DeviceConnectionError(self._fault)
            intr = self.intrinsics
            if frame.ndim != 3 or frame.shape[:2] != (intr.height, intr.width):
                raise DeviceFrameError(
                    f"camera frame is {frame.shape}, calibrated for "
                    f"({intr.height}, {intr.width}, 3)"
                )
            if self.settings.undistort and np.any(intr.dist):
                frame = cv2.undistort(frame, intr.K, intr.dist)
            self._fault = None
            return np.ascontiguousarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))

    def stop(self) -> None:
        """Nothing moves in a camera; present so `stop()` reaches every device uniformly."""

    def fault(self) -> str | None:
        return self._fault

    def close(self) -> None:
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None
