"""A real zenoh hub on a free loopback port and gateway settings with a throwaway store."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
import zenoh
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import GatewaySettings
from server.stack import Stack, StackSpec
from workers.runtime.session import ZenohSettings, hub_settings, open_session

KEY = "test-key-0123456789"
HEADERS = {"X-API-Key": KEY}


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


@pytest.fixture()
def client(settings: GatewaySettings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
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
        yield st
    finally:
        st.stop()


@contextmanager
def stack_client(stack: Stack) -> Iterator[httpx.Client]:
    """An HTTP client for the stack's gateway, with the key."""
    with httpx.Client(base_url=stack.spec.url, headers=HEADERS, timeout=20) as c:
        yield c
