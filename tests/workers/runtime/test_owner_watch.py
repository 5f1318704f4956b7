"""`OwnerWatch` over real zenoh: an owner whose token drops is lost at once (its DELETE); an
owner that stays up is never reported lost, and a closed watch reports nothing."""

from __future__ import annotations

import threading
import time

import pytest

from workers.runtime.lease import OwnerWatch, owner_key
from workers.runtime.session import open_session

pytestmark = pytest.mark.timeout(60)
SOON = 0.5  # s: a DELETE arrives within milliseconds on loopback


@pytest.fixture()
def sessions(hub):
    """(the owner's session, the watcher's session), both peers of the hub."""
    owner, watcher = open_session(hub[1]), open_session(hub[1])
    yield owner, watcher
    watcher.close()
    owner.close()


def test_a_dropped_token_is_lost_at_once(sessions) -> None:
    owner, watcher = sessions
    key = owner_key("gw", "job1")
    token = owner.liveliness().declare_token(key)
    lost = threading.Event()
    watch = OwnerWatch(watcher, key, lost.set, "test")
    t0 = time.monotonic()
    token.undeclare()
    assert lost.wait(SOON)
    assert watch.lost and time.monotonic() - t0 < SOON
    watch.close()


def test_an_owner_that_stays_up_is_never_lost(sessions) -> None:
    owner, watcher = sessions
    key = owner_key("gw", "job3")
    token = owner.liveliness().declare_token(key)
    lost = threading.Event()
    watch = OwnerWatch(watcher, key, lost.set, "test")
    assert not lost.wait(6 * SOON)
    watch.close()
    token.undeclare()
    assert not lost.wait(2 * SOON)  # closed: on_lost is never called afterwards
