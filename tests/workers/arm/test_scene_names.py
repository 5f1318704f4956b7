"""An arm node resolving `reset` scene names in its scenes directory, over real zenoh on
loopback with a real PyBullet arm: a user's scene file by its stem, the built-ins still, and a
malformed or unknown one refused on one line naming the file and the field."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
import zenoh

from hyreach.errors import SceneError
from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.scenes import SceneCatalog, builtin_scene_path
from workers.arm.node import serve_arm
from workers.arm.proxy import ZenohArm
from workers.runtime import open_session
from workers.runtime.session import ZenohSettings

APPLE = [0.9, 0.12, 0.035]  # where the user's scene puts the red apple


def user_scene(path: Path) -> Path:
    """The built-in `open` scene with only its red apple, moved, and no jitter."""
    data = yaml.safe_load(builtin_scene_path("open").read_text())
    apple = next(g for g in data["goals"] if g["name"] == "red apple")
    apple["shape"]["position"] = APPLE
    data.update(name="my_desk", goals=[apple], randomization={})
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture()
def arm(
    hub: tuple[zenoh.Session, ZenohSettings], tmp_path: Path
) -> Iterator[tuple[ZenohArm, Path]]:
    """Arm node `s1` (PyBullet, serving truth) whose scenes directory is tmp/scenes; a proxy."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    user_scene(scenes / "my_scene.yaml")
    _, settings = hub
    node_s, cli_s = open_session(settings), open_session(settings)
    backend = PyBulletArm()
    backend.reset("open", 0)  # (truth exists from the first reset on)
    node = serve_arm(node_s, "s1", backend, expose_truth=True, scenes=SceneCatalog((scenes,)))
    proxy = ZenohArm(cli_s, "s1")
    try:
        t0 = time.time()
        while proxy._client.live() != ["s1"] and time.time() - t0 < 10:
            time.sleep(0.05)
        yield proxy, scenes
    finally:
        proxy.close()
        node.close()
        backend.close()
        node_s.close()
        cli_s.close()


def test_reset_by_the_file_stem(arm: tuple[ZenohArm, Path]) -> None:
    proxy, _ = arm
    proxy.reset("my_scene", 3)
    truth = proxy.truth_snapshot("red apple")
    assert np.allclose(truth.goal_centre_m, APPLE, atol=1e-3)  # the file's apple, not open's
    with pytest.raises(SceneError, match="no goal object 'blue mug'"):  # only the file's goals
        proxy.truth_snapshot("blue mug")
    proxy.reset("open", 0)  # the built-ins still resolve
    assert proxy.truth_snapshot("blue mug").goal == "blue mug"


def test_a_malformed_file_is_refused_on_one_line(arm: tuple[ZenohArm, Path]) -> None:
    proxy, scenes = arm
    data = yaml.safe_load((scenes / "my_scene.yaml").read_text())
    data["goals"][0]["shape"]["radius"] = -0.01
    bad = scenes / "broken.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError) as info:
        proxy.reset("broken", 0)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{bad}: invalid scene (1 problem): ")
    assert "goals[0].shape.radius: expected greater than 0" in msg


def test_an_unknown_name_lists_the_scenes(arm: tuple[ZenohArm, Path]) -> None:
    proxy, scenes = arm
    with pytest.raises(SceneError) as info:
        proxy.reset("nope", 0)
    msg = str(info.value)
    assert "unknown scene 'nope'" in msg and "clutter, holes, obstacle, open" in msg
    assert f"{scenes}: my_scene" in msg
