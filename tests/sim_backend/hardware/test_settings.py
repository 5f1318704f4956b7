"""Hardware settings: the committed example config loads, errors name the field."""

from pathlib import Path

import numpy as np
import pytest

from hyreach import ConfigError
from sim_backend.factory import make_backend, parse_backend_config
from sim_backend.hardware import HardwareConfig, load_hardware_config
from sim_backend.hardware.camera import load_intrinsics

EXAMPLE = Path(__file__).resolve().parents[3] / "configs" / "hardware.example.yaml"


def test_the_example_config_loads_and_describes_without_hardware():
    cfg = load_hardware_config(EXAMPLE)
    assert isinstance(cfg, HardwareConfig) and cfg.rigid.type == "ur-rtde"
    assert Path(cfg.camera.calibration).is_file()  # resolved next to the config file
    assert (cfg.upper[6:] == 0).all()  # the example is a dry run: pressures off
    assert cfg.joint_speed == 0.25
    info = make_backend(cfg).describe()  # connects nothing
    assert info.kind == "hardware" and "capture" in info.capabilities
    intr = load_intrinsics(cfg.camera.calibration)
    np.testing.assert_allclose(intr.K, cfg.arm.camera.K, atol=0.01)


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"rigid": {"type": "kuka"}}, "rigid"),
        ({"safety": {"joint_speed": -1}}, "safety.joint_speed"),
        ({"safety": {"joint_lower": [0, 0]}}, "joint_lower must hold 6"),
        ({"tracker": {"port": "/dev/x", "T_sensor_tip": {"quat_xyzw": [0, 0, 0, 0]}}}, "unit"),
    ],
)
def test_bad_settings_name_the_field(tmp_path, patch, match):
    import yaml

    data = yaml.safe_load(EXAMPLE.read_text())
    data.update(patch)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=match):
        load_hardware_config(path)


def test_hardware_type_without_devices_is_a_clear_error():
    with pytest.raises(ConfigError, match="rigid"):
        parse_backend_config({"type": "hardware"})
