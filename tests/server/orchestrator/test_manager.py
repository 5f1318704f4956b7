"""The job manager hands an arm to the next reach only once the arm node has confirmed that the
cancelled reach's motion ended. The arm here stops the way a real one does: `stop` is answered
at once, the motion ends a second later (it decelerates), so a gateway that freed the arm on
the answer would have the next reach refused "the arm is busy". Real zenoh, a real arm node
(planar backend), a stand-in perception worker serving the initial viewpoints."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh
from fastapi.testclient import TestClient

from hyreach.state import ActuationReport
from hyreach.wire import pack, unpack
from server.app import create_app
from server.schemas import JobState, ReachRequest
from server.settings import GatewaySettings
from server.store import INTERRUPTED, JobStore
from sim_backend.factory import make_backend
from sim_backend.protocol import ArmBackend
from tests.server.conftest import HEADERS, KEY, stub_workers, wait_workers
from workers.arm.node import ArmService, serve_arm
from workers.arm.proxy import ZenohArm
from workers.perception.messages import decode_viewpoints_request, encode_viewpoints
from workers.runtime.node import WorkerNode
from workers.runtime.session import ZenohSettings, open_session

ARM = "slow"


class Decelerating:
    """A planar arm whose motions take `motion_s` unless stopped and end `decel_s` after the
    stop, as a real arm decelerates."""

    def __init__(self, inner: ArmBackend, motion_s: float = 20.0, decel_s: float = 1.0) -> None:
        self.inner, self.motion_s, self.decel_s = inner, motion_s, decel_s
        self.moving = threading.Event()
        self._stop = threading.Event()

    def actuate(self, u: np.ndarray) -> ActuationReport:
        self._stop.clear()  # stop() halts the motion in progress, not a later one
        self.moving.set()
        try:
            if self._stop.wait(self.motion_s):
                time.sleep(self.decel_s)
            return self.inner.actuate(u)
        finally:
            self.moving.clear()

    def stop(self) -> None:
        self._stop.set()
        self.inner.stop()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


@pytest.fixture()
def arm(hub: tuple[zenoh.Session, ZenohSettings]) -> Iterator[Decelerating]:
    """Arm node `slow` and perception worker `v1` (the initial viewpoints: a step off home)
    on their own session, with stand-in planning and control tokens."""
    session = open_session(hub[1])
    backend = Decelerating(make_backend("planar"))
    backend.reset("open", 0)

    def viewpoints(data: bytes) -> bytes:
        req, _, _ = decode_viewpoints_request(data)
        home = np.asarray(req.home, float)
        acts = [
            home + np.r_[0.0, 0.05 * (i + 1), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for i in range(2)
        ]
        return encode_viewpoints(np.array(acts), [0.0, 0.0], {})

    node = serve_arm(session, ARM, backend)  # type: ignore[arg-type]
    perception = WorkerNode(session, "perception", "v1", {"viewpoints": viewpoints})
    try:
        with stub_workers(session, kinds=("planning", "control")):
            yield backend
    finally:
        perception.close()
        node.close()
        backend.close()
        session.close()


def _events(client: TestClient, job: str, until: set[str], timeout: float = 30) -> list[dict]:
    gw = client.app.state.gateway  # type: ignore[attr-defined]
    t0 = time.time()
    while time.time() - t0 < timeout:
        events = [e.model_dump() for e in gw.store.events(job)]
        if any(e["type"] in until for e in events):
            return events
        time.sleep(0.05)
    raise AssertionError(f"none of {until} in {timeout} s")


def test_cancel_mid_motion_then_resubmit_gets_the_arm(
    tmp_path: Path, hub: tuple[zenoh.Session, ZenohSettings], arm: Decelerating
) -> None:
    settings = GatewaySettings(api_key=KEY, db_path=tmp_path / "jobs.db", zenoh=hub[1])
    with TestClient(create_app(settings)) as c:
        wait_workers(c)
        r = c.post("/reach", json={"goal": "the red apple", "arm_id": ARM}, headers=HEADERS)
        job = r.json()["id"]
        assert arm.moving.wait(20), _events(c, job, {"final"})  # EXPLORING: the first move
        r = c.delete(f"/reach/{job}", headers=HEADERS)
        assert r.status_code == 200 and r.json()["state"] == "CANCELLED"
        body = {"goal": "the red apple", "arm_id": ARM, "scene": "open"}
        again = c.post("/reach", json=body, headers=HEADERS).json()["id"]  # at once
        events = _events(c, again, {"arm_reset", "final"})
        assert "arm_reset" in [e["type"] for e in events], events[-1]["data"]  # not "busy"
        assert arm.moving.wait(20)
        assert c.delete(f"/reach/{again}", headers=HEADERS).json()["state"] == "CANCELLED"


def test_a_restarted_gateway_stops_the_arm_before_marking_its_job_interrupted(
    tmp_path: Path, hub: tuple[zenoh.Session, ZenohSettings], arm: Decelerating
) -> None:
    """A gateway killed mid-path: its store still says EXECUTING, the path goes on without it.
    The next gateway stops that arm (until the node confirms its motion ended), then marks
    the job FAILED("interrupted"); a new reach on the arm then gets it (not "busy")."""
    db = tmp_path / "jobs.db"
    store = JobStore(db)
    old = uuid.uuid4().hex
    store.create(old, ReachRequest(goal="the red apple", arm_id=ARM))
    store.set_state(old, JobState.EXECUTING)
    store.close()
    session = open_session(hub[1])
    leftover = ZenohArm(session, ARM)  # the dead gateway's path, still being driven
    ended: dict[str, Any] = {}

    def move() -> None:
        u = np.r_[arm.joint_state().positions, arm.joint_state().pressures]
        leftover.actuate(u)
        ended["at"] = time.time()

    mover = threading.Thread(target=move)
    t0 = time.time()
    while time.time() - t0 < 10:
        try:
            leftover.describe()
            break
        except Exception:
            time.sleep(0.05)
    mover.start()
    try:
        assert arm.moving.wait(10)
        settings = GatewaySettings(api_key=KEY, db_path=db, zenoh=hub[1])
        with TestClient(create_app(settings)) as c:
            job = c.get(f"/reach/{old}", headers=HEADERS).json()
            assert job["state"] == "FAILED" and job["reason"] == INTERRUPTED
            assert "at" in ended, "the arm was still moving when the job was marked interrupted"
            assert not arm.moving.is_set()  # (stopped: a motion here lasts 20 s unless stopped)
            marked = c.app.state.gateway.store.get(old).updated  # type: ignore[attr-defined]
            assert ended["at"] <= marked, "marked interrupted before the arm confirmed it stopped"
            wait_workers(c)
            body = {"goal": "the red apple", "arm_id": ARM, "scene": "open"}
            again = c.post("/reach", json=body, headers=HEADERS).json()["id"]
            events = _events(c, again, {"arm_reset", "final"})
            assert "arm_reset" in [e["type"] for e in events], events[-1]["data"]  # not "busy"
            assert arm.moving.wait(20)
            assert c.delete(f"/reach/{again}", headers=HEADERS).json()["state"] == "CANCELLED"
    finally:
        arm.stop()
        mover.join(10)
        leftover.close()
        session.close()


def test_stop_asked_to_wait_answers_once_the_motion_ended() -> None:
    backend = Decelerating(make_backend("planar"), decel_s=0.5)
    backend.reset("open", 0)
    service = ArmService(backend)  # type: ignore[arg-type]
    u = np.r_[backend.joint_state().positions, backend.joint_state().pressures]
    try:
        mover = threading.Thread(target=service.actuate, args=(pack("actuate", {}, {"u": u}),))
        mover.start()
        assert backend.moving.wait(10)
        t0 = time.monotonic()
        assert unpack(service.stop(pack("stop", {})))[1] == {}  # at once, as before
        assert time.monotonic() - t0 < 0.2 and backend.moving.is_set()
        kind, body, _ = unpack(service.stop(pack("stop", {"wait_s": 5.0})))
        assert kind == "stopped" and body == {"idle": True} and not backend.moving.is_set()
        mover.join(5)
        service.reset(pack("reset", {"scene": "open", "seed": 0}))  # the arm is free
    finally:
        backend.close()


def test_the_time_profile_splits_each_section_into_its_parts() -> None:
    """`spend` inside `timed` lands in that section; `other` is what no call accounts for;
    worker-measured parts (inside a call) do not count twice."""
    import time as _time

    from server.orchestrator.context import JobContext

    ctx = JobContext.__new__(JobContext)  # only the timing fields are used
    ctx.timings, ctx.profile, ctx.section = {}, {}, "outside"
    with ctx.timed("exploring"):
        ctx.spend("arm.actuate", 0.2)
        ctx.spend("arm.actuate", 0.1)
        ctx.spend("worker.perception.score", 0.05)  # inside a call: not added to the calls
        _time.sleep(0.35)
    ctx.spend("arm.stop", 1.0)  # outside any section
    prof = ctx.time_profile()
    assert set(prof) == {"exploring"}
    assert prof["exploring"]["arm.actuate"] == pytest.approx(0.3)
    assert prof["exploring"]["worker.perception.score"] == pytest.approx(0.05)
    assert prof["exploring"]["other"] == pytest.approx(ctx.timings["exploring"] - 0.3, abs=1e-3)
    assert ctx.profile["outside"] == {"arm.stop": 1.0}
    ctx.spend_all("worker.x", {"a": 0.5, "bad": float("nan"), "neg": -1.0, "text": "no"})
    assert (
        ctx.profile["outside"]["worker.x.a"] == 0.5 and "worker.x.bad" not in ctx.profile["outside"]
    )
