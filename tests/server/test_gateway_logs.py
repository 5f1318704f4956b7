"""The gateway's JSON lines follow one job: accepted, started, its stages, each worker call
(with its duration and failover), its end with the reason; and the arm node the job calls over
real zenoh logs its requests under the same job id and stage."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh
from fastapi.testclient import TestClient

from hyreach.state import BackendInfo, JointState
from hyreach.wire import pack
from server.app import create_app
from server.settings import GatewaySettings
from tests.server.conftest import HEADERS, stub_workers, wait_workers
from workers.arm.messages import pack_info, pack_joints
from workers.runtime import WorkerNode, logs, open_session
from workers.runtime.session import ZenohSettings


@pytest.fixture()
def log_file(tmp_path: Path) -> Iterator[Path]:
    """This process's JSON lines, to a file, for the test only."""
    root = logging.getLogger()
    level = root.level
    out = tmp_path / "gateway.jsonl"
    handlers = logs.configure_logging("gateway", log_file=out, console=False)
    yield out
    for h in handlers:
        root.removeHandler(h)
        h.close()
    root.setLevel(level)


def _stub_arm(session: zenoh.Session, arm_id: str) -> WorkerNode:
    """An arm node that can be held, read and described; the job then fails in EXPLORING
    (the perception worker is a token only, serving nothing)."""
    joints = JointState(np.zeros(6), np.zeros(6), np.zeros(3))
    info = BackendInfo("planar", frozenset(), np.full(9, -1.0), np.full(9, 1.0))
    handlers = {
        "acquire": lambda d: pack("held", {"arm_id": arm_id}),
        "release": lambda d: pack("released", {"arm_id": arm_id, "released": True, "idle": True}),
        "joints": lambda d: pack_joints(joints),
        "describe": lambda d: pack_info(info),
        "stop": lambda d: pack("stopped", {"idle": True}),
    }
    return WorkerNode(session, "arm", arm_id, handlers)


def test_one_job_can_be_followed_in_the_lines(
    settings: GatewaySettings, hub: tuple[zenoh.Session, ZenohSettings], log_file: Path
) -> None:
    arm_session = open_session(hub[1])
    node = _stub_arm(arm_session, "a1")
    try:
        with (
            stub_workers(hub[0], kinds=("perception", "planning", "control")),
            TestClient(create_app(settings)) as client,
        ):
            wait_workers(client)
            r = client.post(
                "/reach", json={"goal": "the red apple", "arm_id": "a1"}, headers=HEADERS
            )
            assert r.status_code == 202, r.text
            job_id = r.json()["id"]
            t0 = time.time()
            while time.time() - t0 < 15:
                job = client.get(f"/reach/{job_id}", headers=HEADERS).json()
                if job["state"] in ("DONE", "FAILED", "CANCELLED"):
                    break
                time.sleep(0.05)
            assert job["state"] == "FAILED" and "perception" in job["reason"], job
    finally:
        node.close()
        arm_session.close()
    lines = [json.loads(ln) for ln in log_file.read_text().splitlines()]
    mine = [ln for ln in lines if ln.get("job_id") == job_id]
    events = [ln["msg"] for ln in mine]

    def first(msg: str, **match: Any) -> dict[str, Any]:
        found = [ln for ln in mine if ln["msg"] == msg and match.items() <= ln.items()]
        assert found, (msg, match, events)
        return found[0]

    accepted = first("job.accepted", arm="a1", goal="the red apple")
    assert accepted["role"] == "gateway" and accepted["logger"] == "server.orchestrator.manager"
    assert events.index("job.accepted") < events.index("job.started") < events.index("job.ended")
    # the arm is held through the fleet: the gateway's call and the node's lines, one job id
    done = first("worker.call.done", worker="arm/a1", verb="acquire")
    assert done["duration_s"] >= 0 and done["arm"] == "a1"
    first("verb.request", worker="arm/a1", verb="acquire", logger="workers.runtime.node")
    # the job's arm proxy calls run in a thread pool and still carry the job id
    first("verb.reply", worker="arm/a1", verb="joints", ok=True)
    first("verb.request", worker="arm/a1", verb="release")
    stage = first("job.stage", stage="EXPLORING")
    assert stage["round"] == 0
    call = first("worker.call", worker="perception/stub", verb="viewpoints")
    assert call["stage"] == "EXPLORING"
    failover = first("worker.call.failover", worker="perception/stub")
    assert failover["level"] == "WARNING" and "did not serve" in failover["why"]
    first("worker.call.unavailable", kind="perception", stage="EXPLORING")
    ended = first("job.ended", state="FAILED")
    assert ended["stage"] == "FAILED" and ended["reason"] == job["reason"]
    assert ended["duration_s"] > 0 and ended["level"] == "WARNING"
    assert {"gateway.up", "gateway.down", "worker.joined"} <= {ln["msg"] for ln in lines}
