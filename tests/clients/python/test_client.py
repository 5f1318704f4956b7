"""The Python clients (sync and async) against a real uvicorn gateway on loopback (no
workers: reaches end FAILED "arm not live", which is enough to exercise every call)."""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn

from clients.python import AsyncHyReachClient, GatewayError, HyReachClient
from server.app import create_app
from server.settings import GatewaySettings
from workers.runtime.session import ZenohSettings, hub_settings, open_session

KEY = "client-test-key-42"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    endpoint = f"tcp/127.0.0.1:{_port()}"
    hub = open_session(hub_settings(endpoint))
    db: Path = tmp_path_factory.mktemp("client") / "jobs.db"
    settings = GatewaySettings(api_key=KEY, db_path=db, zenoh=ZenohSettings(connect=(endpoint,)))
    port = _port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    t0 = time.time()
    while not server.started and time.time() - t0 < 20:
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(10)
    hub.close()


def test_sync_client(url: str) -> None:
    with HyReachClient(url, KEY) as c:
        job = c.reach("the red apple", arm_id="ghost", options={"tau": 4})
        assert job.request.options.tau == 4 and job.url == f"/reach/{job.id}"
        events = list(c.events(job.id))
        assert [e.seq for e in events] == list(range(1, len(events) + 1))
        assert events[-1].type == "final" and events[-1].data["state"] == "FAILED"
        assert list(c.events(job.id, after=events[-2].seq)) == events[-1:]
        assert c.wait(job.id, timeout=10).state.value == "FAILED"
        assert c.job(job.id).reason.startswith("arm 'ghost' is not live")
        assert any(j.id == job.id for j in c.jobs().items)
        assert set(c.workers()) >= {"arm", "control", "planning", "perception"}
        assert c.stop_arm("ghost").job_id is None
        assert c.artifacts(job.id) == []
        with pytest.raises(GatewayError) as err:
            c.job("0" * 32)
        assert err.value.status == 404


def test_wrong_key_raises_401(url: str) -> None:
    with HyReachClient(url, "not-the-key") as c:
        with pytest.raises(GatewayError) as err:
            c.reach("apple")
        assert err.value.status == 401
    with HyReachClient(url, KEY) as good:
        job = good.reach("apple", arm_id="ghost")
    with HyReachClient(url, "not-the-key") as c, pytest.raises(GatewayError) as err:
        list(c.events(job.id))
    assert err.value.status == 401


def test_async_client(url: str) -> None:
    async def go() -> None:
        async with AsyncHyReachClient(url, KEY) as c:
            jobs = await asyncio.gather(*(c.reach(f"goal {i}", arm_id="ghost") for i in range(5)))
            assert len({j.id for j in jobs}) == 5
            finals = []
            for j in jobs:
                async for ev in c.events(j.id):
                    last = ev
                finals.append(last)
            assert all(f.type == "final" and f.data["state"] == "FAILED" for f in finals)
            assert (await c.job(jobs[0].id)).state.value == "FAILED"
            assert "arm" in await c.workers()

    asyncio.run(go())


def test_cli_reach_follow_json(
    url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from clients.cli.main import main

    rc = main(
        [
            "reach",
            "the red apple",
            "--arm",
            "ghost",
            "--url",
            url,
            "--api-key",
            KEY,
            "--follow",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 1 and out["state"] == "FAILED" and "not live" in out["reason"]
    saved = Path(out["saved"])
    assert (saved / "events.jsonl").exists() and (saved / "result.json").exists()
