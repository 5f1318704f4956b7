"""End to end: a real uvicorn gateway, real zenoh on loopback, the simulated arm (PyBullet,
`open`), a perception worker, a planning worker and two control workers, each its own
process: the whole product, RGB perception included. One stack for the module."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from server.stack import Stack
from tests.server.conftest import HEADERS, KEY, running_stack, stack_client

pytestmark = pytest.mark.timeout(240)


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with running_stack(tmp_path_factory.mktemp("e2e"), perception=1, planning=1, control=2) as st:
        yield st


@pytest.fixture(scope="module")
def http(stack: Stack) -> Iterator[httpx.Client]:
    with stack_client(stack) as c:
        yield c


def ws_url(stack: Stack, job_id: str, after: int = 0) -> str:
    return stack.spec.url.replace("http", "ws") + f"/reach/{job_id}/events?after={after}"


def _connect(url: str, attempts: int = 3):
    """Open the event socket; a refused handshake is retried (a client reconnects with
    ?after=, which the stream's contract allows), and the last refusal is raised."""
    for attempt in range(attempts):
        try:
            return connect(url, additional_headers=HEADERS, open_timeout=10)
        except InvalidStatus as exc:
            if attempt == attempts - 1:  # the body says which layer refused it
                r = exc.response
                raise AssertionError(
                    f"event socket refused: HTTP {r.status_code} {r.headers!r} {r.body!r}"
                ) from exc
            time.sleep(1.0)
    raise AssertionError("unreachable")


def read_events(stack: Stack, job_id: str, after: int = 0, until=None, timeout: float = 120):
    """Events after `after` until the final one (or until `until(event)` is true)."""
    out = []
    with _connect(ws_url(stack, job_id, after)) as ws:
        t0 = time.time()
        while time.time() - t0 < timeout:
            ev = __import__("json").loads(ws.recv(timeout=timeout))
            out.append(ev)
            if ev["type"] == "final" or (until is not None and until(ev)):
                return out
    raise AssertionError(f"no final event within {timeout} s: {out[-3:]}")


def submit(http: httpx.Client, **extra) -> str:
    r = http.post("/reach", json={"goal": "the red apple", "scene": "open", **extra})
    assert r.status_code == 202, r.text
    return r.json()["id"]


def test_reach_in_open_succeeds_and_replays_exactly(stack: Stack, http: httpx.Client) -> None:
    job = submit(http)
    head = read_events(stack, job, until=lambda e: e["seq"] == 8)  # then the client drops
    tail = read_events(stack, job, after=head[-1]["seq"])  # ... and reconnects with after=N
    events = head + tail
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))  # none lost or twice
    states = [e["data"]["state"] for e in events if e["type"] == "state"]
    assert states == [
        "QUEUED",
        "EXPLORING",
        "RECONSTRUCTING",
        "DETECTING",
        "PLANNING",
        "EXECUTING",
        "DONE",
    ]
    final = events[-1]
    assert final["type"] == "final" and final["data"]["state"] == "DONE", final
    result = final["data"]["result"]
    assert result["reached"]
    assert min(result["tip_error_m"], result["target_distance_m"]) < 0.02  # sensed, perceived
    assert {"exploring", "reconstructing", "planning", "executing"} <= set(result["timings_s"])
    # the service's own time profile: each section split into its calls and the rest
    profile = result["profile_s"]
    assert set(profile) == set(result["timings_s"])
    assert profile["exploring"]["arm.actuate"] > 0 and profile["exploring"]["arm.capture"] > 0
    assert profile["reconstructing"]["call.perception.reconstruct"] > 0
    assert any(k.startswith("worker.perception.") for k in profile["reconstructing"])
    assert profile["executing"]["worker.control.arm.actuate"] > 0
    for name, parts in profile.items():  # the calls and the rest add up to the section
        calls = sum(v for k, v in parts.items() if k.startswith(("call.", "arm.")))
        assert calls + parts["other"] >= result["timings_s"][name] - 1e-3, name
    assert sum(e["type"] == "waypoint" for e in events) == result["waypoints"]
    assert sum(e["type"] == "view" for e in events) == result["views"] >= 6
    # a full replay is the same stream
    assert read_events(stack, job) == events
    job_row = http.get(f"/reach/{job}").json()
    assert job_row["state"] == "DONE" and job_row["last_seq"] == len(events)
    names = http.get(f"/reach/{job}/artifacts").json()
    assert "path.png" in names and "view_00.png" in names
    png = http.get(f"/reach/{job}/artifacts/path.png")
    assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"


def test_cli_reach_follow_saves_the_run(stack: Stack, tmp_path: Path, capsys) -> None:
    import json

    from clients.cli.main import main

    rc = main(
        [
            "reach",
            "the red apple",
            "--scene",
            "open",
            "--url",
            stack.spec.url,
            "--api-key",
            KEY,
            "--follow",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["state"] == "DONE", out
    saved = Path(out["saved"])
    assert (saved / "path.png").read_bytes()[:4] == b"\x89PNG"
    assert len(list(saved.glob("view_*.png"))) >= 6
    lines = (saved / "events.jsonl").read_text().splitlines()
    assert json.loads(lines[-1])["type"] == "final"


def test_ws_without_key_is_closed_with_policy_code(stack: Stack, http: httpx.Client) -> None:
    from websockets.exceptions import ConnectionClosed

    job = http.get("/reach?limit=1").json()["items"][0]["id"]
    with connect(ws_url(stack, job), open_timeout=10) as ws, pytest.raises(ConnectionClosed) as e:
        ws.recv(timeout=10)
    assert e.value.rcvd is not None and e.value.rcvd.code == 1008
    assert httpx.get(f"{stack.spec.url}/reach/{job}").status_code == 401


def _mid_motion(stack: Stack, job: str) -> list[dict]:
    return read_events(stack, job, until=lambda e: e["type"] == "waypoint")


def test_cancel_halts_mid_motion(stack: Stack, http: httpx.Client) -> None:
    job = submit(http)
    seen = _mid_motion(stack, job)
    t0 = time.time()
    r = http.delete(f"/reach/{job}")
    assert r.status_code == 200
    rest = read_events(stack, job, after=seen[-1]["seq"], timeout=30)
    assert time.time() - t0 < 15
    assert rest[-1]["data"]["state"] == "CANCELLED"
    waypoints = [e for e in seen + rest if e["type"] == "waypoint"]
    planned = next(e for e in seen if e["type"] == "plan")["data"]["waypoints"] - 1
    assert len(waypoints) < planned  # halted before the end of the path


def test_arm_stop_halts_mid_motion(stack: Stack, http: httpx.Client) -> None:
    job = submit(http)
    seen = _mid_motion(stack, job)
    r = http.post("/arms/arm0/stop")
    assert r.status_code == 200 and r.json()["job_id"] == job
    assert r.json()["control_workers_stopped"] == 2 and r.json()["arm_stopped"]
    rest = read_events(stack, job, after=seen[-1]["seq"], timeout=30)
    assert rest[-1]["data"]["state"] == "CANCELLED"
    assert rest[-1]["data"]["reason"] == "arm stopped by operator"


def test_cancel_then_resubmit_gets_the_arm(stack: Stack, http: httpx.Client) -> None:
    """The gateway frees an arm for the next reach only once the arm node has confirmed that
    its motion ended. A reach cancelled while its arm resets into another scene (seconds, not
    stoppable) or while it explores, and the next reach on the same arm submitted at once: that
    one gets the arm and moves it, never failing "the arm is busy"."""
    job = submit(http, scene="clutter")
    time.sleep(0.3)  # the arm is resetting into clutter (about 2 s)
    r = http.delete(f"/reach/{job}")
    assert r.status_code == 200 and r.json()["state"] == "CANCELLED"
    r = http.post("/reach", json={"goal": "the red apple"})  # no reset: it moves at once
    assert r.status_code == 202, r.text
    job = r.json()["id"]
    events = read_events(stack, job, until=lambda e: e["type"] in ("view", "final"))
    assert events[-1]["type"] == "view", events[-1]["data"]
    for delay in (0.0, 0.1, 0.2):  # cancelled while exploring, at a different moment each time
        time.sleep(delay)
        r = http.delete(f"/reach/{job}")
        assert r.status_code == 200 and r.json()["state"] == "CANCELLED"
        job = submit(http)  # at once, on the same arm (resetting it into `open`)
        events = read_events(stack, job, until=lambda e: e["type"] in ("view", "final"))
        assert events[-1]["type"] == "view", events[-1]["data"]
    http.delete(f"/reach/{job}")


def test_killing_the_control_worker_fails_over(stack: Stack, http: httpx.Client) -> None:
    job = submit(http)
    seen = read_events(stack, job, until=lambda e: e["type"] == "execution")
    victim = seen[-1]["data"]["worker"]
    seen += read_events(stack, job, after=seen[-1]["seq"], until=lambda e: e["type"] == "waypoint")
    proc = next(p for p in stack.procs if p.name == f"control-{victim}")
    os.kill(proc.popen.pid, signal.SIGKILL)
    t0 = time.time()
    rest = read_events(stack, job, after=seen[-1]["seq"], timeout=90)
    assert time.time() - t0 < 90  # never a hang
    failover = [e for e in rest if e["type"] == "worker_failover"]
    assert failover and failover[0]["data"]["worker"] == victim
    final = rest[-1]["data"]
    # the other control worker carried on from the first waypoint not done
    started = [e["data"] for e in rest if e["type"] == "execution" and e["data"]["started"]]
    assert started and started[0]["worker"] != victim and started[0]["from_index"] >= 1
    assert final["state"] in ("DONE", "FAILED"), final
    if final["state"] == "FAILED":
        assert final["reason"]
