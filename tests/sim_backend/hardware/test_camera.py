"""The OpenCV camera driver on the emulated image sequence."""

import numpy as np
import pytest

from hyreach import ConfigError
from hyreach.arm_description import CameraSpec
from sim_backend.hardware.camera import OpenCVCamera
from sim_backend.hardware.emulators.camera import write_camera_files
from sim_backend.hardware.settings import OpenCVCameraSettings


def test_frames_loop_undistorted_with_the_calibrated_K(tmp_path):
    spec = CameraSpec()
    source, calib = write_camera_files(tmp_path, spec, n_frames=3)
    cam = OpenCVCamera(OpenCVCameraSettings(source=source, calibration=str(calib), loop=True),
                       (spec.width, spec.height))  # fmt: skip
    cam.connect()
    try:
        frames = [cam.read() for _ in range(5)]  # past the end: the sequence rewinds
        assert all(f.shape == (spec.height, spec.width, 3) and f.dtype == np.uint8 for f in frames)
        np.testing.assert_array_equal(frames[0], frames[3])
        np.testing.assert_allclose(cam.K, spec.K)
    finally:
        cam.close()


def test_a_calibration_for_another_size_is_refused(tmp_path):
    source, calib = write_camera_files(tmp_path, CameraSpec(width=160, height=120), n_frames=1)
    cam = OpenCVCamera(OpenCVCameraSettings(source=source, calibration=str(calib)), (320, 240))
    with pytest.raises(ConfigError, match="calibrated for 160x120"):
        cam.connect()
    with pytest.raises(ConfigError, match="not found"):
        OpenCVCamera(OpenCVCameraSettings(source=0, calibration=str(tmp_path / "no.yaml")),
                     (320, 240)).connect()  # fmt: skip
