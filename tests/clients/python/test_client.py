"""The Python clients (sync and async) against a real uvicorn gateway on loopback (stand-in
worker tokens, no arm `ghost`: reaches end FAILED "arm not live", which is enough to exercise
every call); the event stream of an ended job, and outlasting a gateway outage."""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import uvicorn

from clients.python import AsyncHyReachClient, GatewayError, HyReachClient
from server.app import create_app
from server.settings import GatewaySettings
from tests.server.conftest import stub_workers
from workers.runtime.session import ZenohSettings, hub_settings, open_session

KEY = "client-test-key-42"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def serving(settings: GatewaySettings, port: int) -> Iterator[str]:
    """A uvicorn gateway on 127.0.0.1:`port` in a thread; its URL."""
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    t0 = time.time()
    while not server.started and time.time() - t0 < 20:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(10)


@pytest.fixture(scope="module")
def hub() -> Iterator[ZenohSettings]:
    """A zenoh hub with a stand-in token for each worker kind a reach needs (no arm `ghost`)."""
    endpoint = f"tcp/127.0.0.1:{_port()}"
    session = open_session(hub_settings(endpoint))
    with stub_workers(session):
        yield ZenohSettings(connect=(endpoint,))
    session.close()


@pytest.fixture(scope="module")
def url(tmp_path_factory: pytest.TempPathFactory, hub: ZenohSettings) -> Iterator[str]:
    db: Path = tmp_path_factory.mktemp("client") / "jobs.db"
    settings = GatewaySettings(api_key=KEY, db_path=db, zenoh=hub)
    with serving(settings, _port()) as u:
        with HyReachClient(u, KEY) as c:  # until the gateway sees the stand-in workers
            t0 = time.time()
            while not all(c.workers().values()) and time.time() - t0 < 10:
                time.sleep(0.05)
        yield u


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
        assert c.stop_arm("stub").job_id is None
        with pytest.raises(GatewayError) as err:
            c.stop_arm("ghost")
        assert err.value.status == 404 and "ghost" in str(err.value.detail)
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
            goals = ["apple", "pear", "the blue mug", "the red one", "a cube"]
            jobs = await asyncio.gather(*(c.reach(g, arm_id="ghost") for g in goals))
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


def test_an_unknown_goal_word_is_one_clear_message(
    url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from clients.cli.main import main

    with HyReachClient(url, KEY) as c:
        before = c.jobs().total
        with pytest.raises(GatewayError) as err:
            c.reach("the flurb", arm_id="ghost")
        assert err.value.status == 422
        assert str(err.value).startswith("HTTP 422: goal: no idea what 'flurb' means: ")
        assert "[{" not in str(err.value)  # the field errors, not their repr
        cli = ["reach", "the flurb", "--arm", "ghost", "--url", url, "--api-key", KEY]
        assert main([*cli, "--follow", "--out", str(tmp_path)]) == 2
        out = capsys.readouterr()
        assert out.err.startswith("hyreach: error: HTTP 422: goal: no idea what 'flurb' means")
        assert "Traceback" not in out.err and out.out == ""
        assert not list(tmp_path.iterdir())  # nothing followed, nothing saved
        assert c.jobs().total == before

    async def go() -> None:
        async with AsyncHyReachClient(url, KEY) as a:
            with pytest.raises(GatewayError) as aerr:
                await a.reach("a red flurb", arm_id="ghost")
            assert aerr.value.status == 422 and "'flurb'" in str(aerr.value)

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


@pytest.mark.timeout(60)
def test_events_of_an_ended_job_after_its_last_event_return(url: str) -> None:
    with HyReachClient(url, KEY) as c:
        job = c.reach("apple", arm_id="ghost")
        last = c.wait(job.id, timeout=10).last_seq
        assert list(c.events(job.id, after=last)) == []
        assert list(c.events(job.id, after=last + 5)) == []
        with pytest.raises(GatewayError) as err:
            list(c.events(job.id, after=-1))
        assert err.value.status == 400 and "after" in str(err.value.detail)

    async def go() -> None:
        async with AsyncHyReachClient(url, KEY) as c:
            assert [ev async for ev in c.events(job.id, after=last)] == []

    asyncio.run(go())


@pytest.mark.timeout(120)
def test_events_outlast_a_gateway_outage(tmp_path: Path, hub: ZenohSettings) -> None:
    settings = GatewaySettings(api_key=KEY, db_path=tmp_path / "jobs.db", zenoh=hub)
    port = _port()
    with serving(settings, port) as url, HyReachClient(url, KEY) as c:
        job = c.reach("apple", arm_id="ghost")
        n = c.wait(job.id, timeout=10).last_seq
    # the gateway is down, and comes back 10 s later: the default deadline outlasts that
    done = threading.Event()

    def restart() -> None:
        time.sleep(10)
        with serving(settings, port):
            done.wait(60)

    thread = threading.Thread(target=restart, daemon=True)
    thread.start()
    t0 = time.time()
    try:
        with HyReachClient(url, KEY) as c:
            events = list(c.events(job.id))
    finally:
        done.set()
        thread.join(20)
    assert time.time() - t0 > 9
    assert [e.seq for e in events] == list(range(1, n + 1)) and events[-1].type == "final"
    # down again: a short deadline gives up, about then
    t0 = time.time()
    with HyReachClient(url, KEY) as c, pytest.raises(GatewayError):
        list(c.events(job.id, deadline=2.0))
    assert 1.5 < time.time() - t0 < 6


@contextmanager
def dropping_handshakes(port: int) -> Iterator[list[float]]:
    """A listener on 127.0.0.1:`port` that accepts each connection and closes it without an
    answer, as a gateway killed (or shutting down) after the kernel accepted the connection;
    yields the times it dropped one."""
    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", port))
    listener.listen()
    listener.settimeout(0.1)
    dropped: list[float] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            conn.recv(4096)  # the handshake request, unanswered
            conn.close()
            dropped.append(time.time())

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield dropped
    finally:
        stop.set()
        thread.join(5)
        listener.close()


@pytest.mark.timeout(120)
def test_events_outlast_handshakes_cut_short(tmp_path: Path, hub: ZenohSettings) -> None:
    """A handshake the server drops before answering (websockets' InvalidMessage) is one
    more outage to wait out, not the end of the stream."""
    settings = GatewaySettings(api_key=KEY, db_path=tmp_path / "jobs.db", zenoh=hub)
    port = _port()
    with serving(settings, port) as url, HyReachClient(url, KEY) as c:
        job = c.reach("apple", arm_id="ghost")
        n = c.wait(job.id, timeout=10).last_seq
    done = threading.Event()
    dropped: list[float] = []

    def flaky_then_back() -> None:
        with dropping_handshakes(port) as d:
            time.sleep(3)
            dropped.extend(d)
        with serving(settings, port):
            done.wait(60)

    thread = threading.Thread(target=flaky_then_back, daemon=True)
    thread.start()
    time.sleep(0.5)
    try:
        with HyReachClient(url, KEY) as c:
            events = list(c.events(job.id, deadline=30))
    finally:
        done.set()
        thread.join(20)
    assert dropped, "no handshake was dropped"
    assert [e.seq for e in events] == list(range(1, n + 1)) and events[-1].type == "final"
