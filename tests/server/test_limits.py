"""Slow clients against the gateway as `python -m server` runs it (uvicorn, real sockets): a
request whose headers, or body, stop half way is dropped within a few seconds."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import zenoh

from server.settings import GatewaySettings
from tests.server.conftest import KEY, free_port
from workers.runtime.session import ZenohSettings

LIMIT_S = 1.0  # the gateway's header and body timeouts here


@pytest.fixture(scope="module")
def gateway(
    tmp_path_factory: pytest.TempPathFactory, hub: tuple[zenoh.Session, ZenohSettings]
) -> Iterator[int]:
    """`python -m server` on a free port; its port."""
    tmp = tmp_path_factory.mktemp("limits")
    port = free_port()
    env = {
        "HYREACH_API_KEY": KEY,
        "HYREACH_DB_PATH": str(tmp / "jobs.db"),
        "HYREACH_ZENOH__CONNECT": json.dumps(list(hub[1].connect)),
        "HYREACH_HEADER_TIMEOUT_S": str(LIMIT_S),
        "HYREACH_BODY_TIMEOUT_S": str(LIMIT_S),
    }
    with (tmp / "gateway.log").open("wb") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "server", "--port", str(port)],
            env={**os.environ, **env},
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        t0 = time.time()
        while time.time() - t0 < 90:
            assert proc.poll() is None, Path(tmp / "gateway.log").read_text()[-2000:]
            try:
                if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        yield port
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _until_closed(sock: socket.socket, wait: float = 8.0) -> tuple[float, bytes]:
    """Seconds until the server closed the connection, and what it sent before."""
    sock.settimeout(wait)
    t0, data = time.monotonic(), b""
    try:
        while chunk := sock.recv(4096):
            data += chunk
    except ConnectionResetError:
        pass
    return time.monotonic() - t0, data


@pytest.mark.parametrize(
    "sent",
    [b"", b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "],
    ids=["nothing", "half the headers"],
)
def test_half_sent_headers_are_dropped(gateway: int, sent: bytes) -> None:
    with socket.create_connection(("127.0.0.1", gateway)) as s:
        s.sendall(sent)
        took, data = _until_closed(s)
    assert data == b"" and took < LIMIT_S + 2


def test_half_sent_body_is_408(gateway: int) -> None:
    head = (
        "POST /reach HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        f"X-API-Key: {KEY}\r\nContent-Length: 100\r\n\r\n"
    )
    with socket.create_connection(("127.0.0.1", gateway)) as s:
        s.sendall(head.encode() + b'{"goal": ')
        took, data = _until_closed(s)
    assert data.startswith(b"HTTP/1.1 408") and took < LIMIT_S + 2


def test_a_whole_request_still_works(gateway: int) -> None:
    with socket.create_connection(("127.0.0.1", gateway)) as s:
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        _, data = _until_closed(s)
    assert data.startswith(b"HTTP/1.1 200")


def test_the_defaults_are_a_few_seconds() -> None:
    s = GatewaySettings(api_key=KEY)
    assert 0 < s.header_timeout_s <= 10 and 0 < s.body_timeout_s <= 30
