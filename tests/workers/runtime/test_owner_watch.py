"""`OwnerWatch` over real zenoh: an owner whose token drops is lost at once; when the drop
itself never reaches the watch (the fault bench saw an arm node keep a killed gateway's job as
its holder for good), the watch's liveliness queries find the owner gone within about a
second; an owner that stays up is never reported lost."""

from __future__ import annotations

import threading
import time

import pytest

from workers.runtime.lease import POLL_MISSES, POLL_S, OwnerWatch, owner_key
from workers.runtime.session import open_session

pytestmark = pytest.mark.timeout(60)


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
    assert lost.wait(POLL_S)  # the DELETE, before any query could tell
    assert watch.lost and time.monotonic() - t0 < POLL_S
    watch.close()


def test_a_missed_drop_is_found_by_the_queries(sessions) -> None:
    owner, watcher = sessions
    key = owner_key("gw", "job2")
    token = owner.liveliness().declare_token(key)
    lost = threading.Event()
    watch = OwnerWatch(watcher, key, lost.set, "test")
    watch._sub.undeclare()  # the DELETE will not reach this watch
    watch._sub = watcher.liveliness().declare_subscriber("test/nothing", lambda _: None)
    time.sleep(2 * POLL_S)
    assert not lost.is_set()  # up: the queries find it
    t0 = time.monotonic()
    token.undeclare()
    assert lost.wait(10), "the queries did not find the owner gone"
    assert time.monotonic() - t0 < (POLL_MISSES + 2) * POLL_S + 1.0
    watch.close()


def test_an_owner_that_stays_up_is_never_lost(sessions) -> None:
    owner, watcher = sessions
    key = owner_key("gw", "job3")
    token = owner.liveliness().declare_token(key)
    lost = threading.Event()
    watch = OwnerWatch(watcher, key, lost.set, "test")
    assert not lost.wait(6 * POLL_S)
    watch.close()
    token.undeclare()
    assert not lost.wait(2 * POLL_S)  # closed: on_lost is never called afterwards
