"""A real zenoh hub on a free loopback port for worker tests."""

import socket

import pytest

from workers.runtime.session import ZenohSettings, hub_settings, open_session


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def hub():
    """(hub session, settings for peers that join it); closed after the test."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    session = open_session(hub_settings(endpoint))
    yield session, ZenohSettings(connect=(endpoint,))
    session.close()
