"""A real zenoh hub on a free loopback port and gateway settings with a throwaway store."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import GatewaySettings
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
