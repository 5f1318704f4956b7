"""Zenoh sessions opened as the stack opens them listen on loopback only, still find each other
there, and listen elsewhere only when told to (`--listen`, `HYREACH_ZENOH__LISTEN`)."""

import socket
import time

import psutil
import pytest

from clients.cli.main import build_parser
from clients.cli.worker_commands import _settings
from server.settings import GatewaySettings
from workers.runtime.session import ZenohSettings, open_session

LOOPBACK = {"127.0.0.1", "::1"}
LISTEN_ENV = "HYREACH_ZENOH__LISTEN"


def listening(pid: int | None = None) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket listening and every unconnected UDP socket."""
    out = []
    for c in psutil.Process(pid).net_connections(kind="inet"):
        if c.status == psutil.CONN_LISTEN or (c.type == socket.SOCK_DGRAM and not c.raddr):
            out.append((c.laddr.ip, c.laddr.port))
    return out


def _worker_settings(*argv: str) -> ZenohSettings:
    settings: ZenohSettings = _settings(build_parser().parse_args(["worker", "planning", *argv]))
    return settings


def test_peers_listen_on_loopback_only_and_find_each_other(hub, monkeypatch) -> None:
    monkeypatch.delenv(LISTEN_ENV, raising=False)
    hub_session, peer = hub
    endpoint = peer.connect[0]
    worker = _worker_settings("--connect", endpoint)  # `hyreach worker ... --connect EP`
    monkeypatch.setenv("HYREACH_API_KEY", "test-key-0123456789")
    monkeypatch.setenv("HYREACH_ZENOH__CONNECT", f'["{endpoint}"]')
    gateway = GatewaySettings().zenoh  # the gateway under `hyreach serve`
    assert gateway.connect == worker.connect == (endpoint,)
    a, b = open_session(worker), open_session(gateway)
    try:
        time.sleep(1.0)  # the hub's gossip: the peers connect to each other's listener
        ours = listening()
        assert ours and all(ip in LOOPBACK for ip, _ in ours), ours
        port = int(endpoint.rsplit(":", 1)[1])
        assert len([p for _, p in ours if p != port]) == 2  # one listener per peer
        hub_session.close()  # now only the direct loopback link between the peers is left
        time.sleep(0.5)
        q = b.declare_queryable("hyreach/test/echo", lambda q: q.reply(q.key_expr, b"hi"))
        time.sleep(0.3)
        replies = [r.ok.payload.to_bytes() for r in a.get("hyreach/test/echo", timeout=3) if r.ok]
        q.undeclare()
        assert replies == [b"hi"]
    finally:
        a.close()
        b.close()


def test_listening_elsewhere_is_explicit(monkeypatch) -> None:
    monkeypatch.delenv(LISTEN_ENV, raising=False)
    assert ZenohSettings().listen_endpoints() == ("tcp/127.0.0.1:0",)
    assert ZenohSettings(mode="client").listen_endpoints() == ()
    assert _worker_settings("--listen", "tcp/0.0.0.0:0").listen_endpoints() == ("tcp/0.0.0.0:0",)
    monkeypatch.setenv(LISTEN_ENV, '["tcp/0.0.0.0:0"]')
    monkeypatch.setenv("HYREACH_API_KEY", "test-key-0123456789")
    assert _worker_settings().listen_endpoints() == ("tcp/0.0.0.0:0",)
    assert GatewaySettings().zenoh.listen_endpoints() == ("tcp/0.0.0.0:0",)
    session = open_session(_worker_settings("--connect", "tcp/127.0.0.1:1"))
    try:
        assert "0.0.0.0" in {ip for ip, _ in listening()}
    finally:
        session.close()
    monkeypatch.setenv(LISTEN_ENV, "tcp/0.0.0.0:0")
    with pytest.raises(ValueError, match="JSON list"):
        _worker_settings()
