"""`POST /reach` naming a scene of the arm node's scenes directory, over real zenoh on loopback
with a real PyBullet arm node: the arm resets into the file; a malformed file or an unknown
name ends the job FAILED with a one-line reason naming the file and the field (never a 500);
a path is no scene name (422)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
import zenoh
from fastapi.testclient import TestClient

from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.scenes import SceneCatalog, builtin_scene_path
from tests.server.conftest import HEADERS
from workers.arm.node import serve_arm
from workers.runtime.session import ZenohSettings, open_session

ARM = "sc1"


@pytest.fixture()
def scenes(hub: tuple[zenoh.Session, ZenohSettings], tmp_path: Path) -> Iterator[Path]:
    """Arm node `sc1` (PyBullet) with scenes directory tmp/scenes: `my_scene` (open with its
    red apple only) and `broken` (a negative radius); yields the directory."""
    d = tmp_path / "scenes"
    d.mkdir()
    data = yaml.safe_load(builtin_scene_path("open").read_text())
    data["goals"] = [g for g in data["goals"] if g["name"] == "red apple"]
    data["randomization"] = {}
    (d / "my_scene.yaml").write_text(yaml.safe_dump(data))
    data["goals"][0]["shape"]["radius"] = -0.01
    (d / "broken.yaml").write_text(yaml.safe_dump(data))
    session = open_session(hub[1])
    backend = PyBulletArm()
    node = serve_arm(session, ARM, backend, scenes=SceneCatalog((d,)))
    try:
        yield d
    finally:
        node.close()
        backend.close()
        session.close()


def _final(client: TestClient, scene: str) -> tuple[dict, list[dict]]:
    """Submit a reach on `ARM` in `scene`; the ended job and its events."""
    body = {"goal": "the red apple", "arm_id": ARM, "scene": scene}
    t0 = time.time()
    while time.time() - t0 < 10:  # until the gateway sees the arm node
        if ARM in client.get("/workers", headers=HEADERS).json()["workers"].get("arm", []):
            break
        time.sleep(0.05)
    r = client.post("/reach", json=body, headers=HEADERS)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    while time.time() - t0 < 30:
        job = client.get(f"/reach/{job_id}", headers=HEADERS).json()
        if job["state"] in ("DONE", "FAILED", "CANCELLED"):
            store = client.app.state.gateway.store  # type: ignore[attr-defined]
            return job, [e.model_dump() for e in store.events(job_id)]
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} did not end")


def test_the_arm_resets_into_its_directorys_scene(client: TestClient, scenes: Path) -> None:
    job, events = _final(client, "my_scene")
    resets = [e["data"] for e in events if e["type"] == "arm_reset"]
    assert resets and resets[0]["scene"] == "my_scene"
    assert "scene" not in job["reason"]  # it ended later (the stub perception serves nothing)


def test_a_malformed_scene_file_fails_on_one_line(client: TestClient, scenes: Path) -> None:
    job, events = _final(client, "broken")
    assert job["state"] == "FAILED"
    reason = job["reason"]
    assert "\n" not in reason
    assert f"{scenes / 'broken.yaml'}: invalid scene (1 problem): " in reason
    assert "goals[0].shape.radius: expected greater than 0" in reason
    assert not [e for e in events if e["type"] == "arm_reset"]


def test_an_unknown_scene_fails_listing_the_scenes(client: TestClient, scenes: Path) -> None:
    job, _ = _final(client, "nope")
    assert job["state"] == "FAILED"
    assert "unknown scene 'nope'" in job["reason"]
    assert "clutter, holes, obstacle, open" in job["reason"]
    assert f"{scenes}: broken, my_scene" in job["reason"]


@pytest.mark.parametrize("scene", ["my_scene.yaml", "scenes/my_scene", "../my_scene", "a b"])
def test_a_path_is_no_scene_name(client: TestClient, scene: str) -> None:
    r = client.post("/reach", json={"goal": "the red apple", "scene": scene}, headers=HEADERS)
    assert r.status_code == 422, r.text
