"""The job store: events are numbered per job without gaps, and a gateway restart loses no
job or event; jobs that were running come back FAILED("interrupted")."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from server.app import create_app
from server.schemas import JobState, ReachRequest, ReachResult
from server.settings import GatewaySettings
from server.store import JobStore
from tests.server.conftest import HEADERS, ws_headers


def test_sequence_numbers_are_per_job_and_gap_free(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "s.db")
    store.create("a" * 32, ReachRequest(goal="apple"))
    store.create("b" * 32, ReachRequest(goal="pear"))
    for i in range(5):
        store.append_event("a" * 32, "state", {"i": i})
    store.append_event("b" * 32, "state", {})
    assert [e.seq for e in store.events("a" * 32)] == [1, 2, 3, 4, 5]
    assert [e.data["i"] for e in store.events("a" * 32, after=3)] == [3, 4]
    assert [e.seq for e in store.events("b" * 32)] == [1]
    assert store.get("a" * 32).last_seq == 5  # type: ignore[union-attr]
    store.close()


def test_restart_loses_nothing_and_interrupts_running_jobs(
    tmp_path: Path, settings: GatewaySettings
) -> None:
    db = settings.db_path
    store = JobStore(db)
    running, done = "c" * 32, "d" * 32
    store.create(running, ReachRequest(goal="apple"))
    store.set_state(running, JobState.PLANNING)
    for t in ("state", "view", "view", "reconstruction", "state"):
        store.append_event(running, t, {"t": t})
    store.create(done, ReachRequest(goal="pear"))
    store.append_event(done, "final", {"state": "DONE"})
    store.set_state(done, JobState.DONE, result=ReachResult(reached=True, tip_error_m=0.004))
    store.put_artifact(running, "view_00.png", "image/png", b"\x89PNG-bytes")
    store.close()

    with TestClient(create_app(settings)) as c:
        job = c.get(f"/reach/{running}", headers=HEADERS).json()
        assert job["state"] == "FAILED" and job["reason"] == "interrupted"
        with c.websocket_connect(f"/reach/{running}/events", headers=ws_headers()) as ws:
            events = [ws.receive_json() for _ in range(7)]
        assert [e["seq"] for e in events] == list(range(1, 8))
        assert [e["type"] for e in events[:5]] == [
            "state",
            "view",
            "view",
            "reconstruction",
            "state",
        ]
        assert events[-1]["type"] == "final" and events[-1]["data"]["state"] == "FAILED"
        assert c.get(f"/reach/{running}/artifacts/view_00.png", headers=HEADERS).content == (
            b"\x89PNG-bytes"
        )
        kept = c.get(f"/reach/{done}", headers=HEADERS).json()
        assert kept["state"] == "DONE" and kept["result"]["tip_error_m"] == 0.004
    # a second restart changes nothing more
    with TestClient(create_app(settings)) as c:
        assert c.get(f"/reach/{running}", headers=HEADERS).json()["last_seq"] == 7
