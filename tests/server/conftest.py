"""A real zenoh hub on a free loopback port, gateway settings with a throwaway store, and
liveliness tokens standing in for a worker of each kind a reach needs."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from types import MappingProxyType

import httpx
import pytest
import zenoh
from fastapi.testclient import TestClient

from bench.fault_bench import check_own_gateway
from server.app import create_app
from server.settings import GatewaySettings
from server.stack import KINDS, Stack, StackSpec
from workers.runtime.node import token_key
from workers.runtime.session import ZenohSettings, hub_settings, open_session

KEY = "test-key-0123456789"
# read-only: starlette's TestClient.websocket_connect adds its own handshake headers
# (sec-websocket-key among them) to the mapping it is given, and a shared dict changed so made
# every later real client send two keys, which the gateway refuses (HTTP 400); give TestClient
# a copy (`ws_headers`)
HEADERS: Mapping[str, str] = MappingProxyType({"X-API-Key": KEY})


def ws_headers() -> dict[str, str]:
    """A fresh copy of `HEADERS` for `TestClient.websocket_connect`, which changes it."""
    return dict(HEADERS)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def hub() -> Iterator[tuple[zenoh.Session, ZenohSettings]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_session(hub_settings(endpoint))
    yield session, ZenohSettings(connect=(endpoint,))
    session.close()


@pytest.fixture()
def settings(tmp_path: Path, hub: tuple[zenoh.Session, ZenohSettings]) -> GatewaySettings:
    return GatewaySettings(api_key=KEY, db_path=tmp_path / "jobs.db", zenoh=hub[1])


@contextmanager
def stub_workers(
    session: zenoh.Session, wid: str = "stub", kinds: tuple[str, ...] = KINDS
) -> Iterator[dict[str, zenoh.LivelinessToken]]:
    """A liveliness token for each of `kinds` (every kind a reach needs), as if worker `wid`
    of it were up (it serves no verb); pop and undeclare one to take that kind away."""
    tokens = {k: session.liveliness().declare_token(token_key(k, wid)) for k in kinds}
    try:
        yield tokens
    finally:
        for t in tokens.values():
            t.undeclare()


@pytest.fixture()
def stubs(hub: tuple[zenoh.Session, ZenohSettings]) -> Iterator[dict[str, zenoh.LivelinessToken]]:
    with stub_workers(hub[0]) as tokens:
        yield tokens


def wait_workers(client: TestClient, timeout: float = 10.0) -> None:
    """Until the gateway sees a worker of every kind a reach needs."""
    fleet = client.app.state.gateway.fleet  # type: ignore[attr-defined]
    t0 = time.time()
    while not all(fleet.live(k)[k] for k in KINDS) and time.time() - t0 < timeout:
        time.sleep(0.02)
    assert all(fleet.live(k)[k] for k in KINDS), f"the gateway sees only {fleet.live()}"


@pytest.fixture()
def client(
    settings: GatewaySettings, stubs: dict[str, zenoh.LivelinessToken]
) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        wait_workers(c)
        yield c


@contextmanager
def running_stack(
    tmp: Path,
    perception: int,
    planning: int,
    control: int,
    scene: str = "open",
    expose_truth: bool = False,
) -> Iterator[Stack]:
    """A whole stack (hub, gateway, workers, one PyBullet arm in `scene`, serving the
    evaluation-only truth with `expose_truth`) on free loopback ports, ready; stopped on exit."""
    spec = StackSpec(
        hub_port=free_port(),
        http_port=free_port(),
        api_key=KEY,
        db_path=tmp / "jobs.db",
        scene=scene,
        perception=perception,
        planning=planning,
        control=control,
        log_dir=tmp / "logs",
        expose_truth=expose_truth,
    )
    st = Stack(spec).start()
    try:
        st.wait_ready(150)
        check_own_gateway(st)  # not another stack's gateway that took the port meanwhile
        yield st
    finally:
        st.stop()


@contextmanager
def stack_client(stack: Stack) -> Iterator[httpx.Client]:
    """An HTTP client for the stack's gateway, with the key."""
    with httpx.Client(base_url=stack.spec.url, headers=HEADERS, timeout=20) as c:
        yield c
