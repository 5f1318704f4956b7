"""Worker nodes and clients over real zenoh sessions on loopback."""

import time

import pytest

from hyreach.errors import LimitError
from hyreach.wire import pack, unpack
from workers.runtime import (
    RemoteError,
    WorkerClient,
    WorkerNode,
    WorkerUnavailableError,
    open_session,
)


def _wait_live(client, n, timeout=5.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if len(client.live()) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"expected {n} live workers, saw {client.live()}")


def test_call_failover_and_errors(hub):
    _, settings = hub
    s1, s2, sc = open_session(settings), open_session(settings), open_session(settings)
    try:

        def echo(tag):
            return lambda data: pack("echo", {"by": tag, "got": unpack(data)[1]})

        def fails(_data):
            raise LimitError("tau must be in 0..25")

        n1 = WorkerNode(s1, "demo", "w1", {"echo": echo("w1"), "fail": fails})
        n2 = WorkerNode(s2, "demo", "w2", {"echo": echo("w2")})
        client = WorkerClient(sc, "demo")
        _wait_live(client, 2)
        assert client.live() == ["w1", "w2"]
        seen = {
            unpack(client.call("echo", pack("q", {"i": i}), timeout=5))[1]["by"] for i in range(4)
        }
        assert seen == {"w1", "w2"}  # round robin over live workers
        with pytest.raises(RemoteError, match="tau") as err:
            client.call("fail", pack("q", {}), worker_id="w1", timeout=5)
        assert err.value.code == "LimitError"
        with pytest.raises(RemoteError) as bad:
            client.call("echo", b"garbage", worker_id="w2", timeout=5)
        assert bad.value.code == "bad_request"
        # a worker that goes away: its token drops and calls go to the other one
        n1.close()
        s1.close()
        t0 = time.time()
        while "w1" in client.live() and time.time() - t0 < 5:
            time.sleep(0.05)
        assert client.live() == ["w2"]
        for _ in range(3):
            assert unpack(client.call("echo", pack("q", {}), timeout=5))[1]["by"] == "w2"
        n2.close()
        t0 = time.time()
        while client.live() and time.time() - t0 < 5:
            time.sleep(0.05)
        with pytest.raises(WorkerUnavailableError, match="no live demo worker"):
            client.call("echo", pack("q", {}), timeout=1)
    finally:
        for s in (s2, sc):
            s.close()


def test_a_silent_worker_times_out_with_a_reason(hub):
    _, settings = hub
    s1, sc = open_session(settings), open_session(settings)
    try:
        node = WorkerNode(s1, "slow", "w1", {"wait": lambda d: (time.sleep(3), d)[1]})
        client = WorkerClient(sc, "slow")
        _wait_live(client, 1)
        t0 = time.time()
        with pytest.raises(WorkerUnavailableError, match="did not answer"):
            client.call("wait", pack("q", {}), timeout=0.5)
        assert time.time() - t0 < 2.5
        node.close()
    finally:
        s1.close()
        sc.close()
