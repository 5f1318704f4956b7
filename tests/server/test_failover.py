"""A perception worker killed mid-call: the job fails over to the other one and carries on; with
none left of that kind the job fails with that reason, promptly. Its own stack (two perception
workers), real processes, real zenoh, the real simulator."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from server.stack import Process, Stack
from tests.server.conftest import running_stack, stack_client
from tests.server.test_e2e import read_events, submit

pytestmark = [pytest.mark.slow, pytest.mark.timeout(400)]
# 8 initial views: reconstructing them keeps a perception worker busy for seconds
OPTIONS = {"views": 8, "explore_rounds": 1, "plan_attempts": 2, "time_budget": 2.0}


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    tmp = tmp_path_factory.mktemp("failover")
    with running_stack(tmp, perception=2, planning=1, control=1) as st:
        yield st


@pytest.fixture(scope="module")
def http(stack: Stack) -> Iterator[httpx.Client]:
    with stack_client(stack) as c:
        yield c


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of a process, all its threads, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def busiest(stack: Stack, kind: str, window: float = 0.5, busy: float = 0.1) -> Process:
    """The live worker process of `kind` serving the call in progress: the one that used the
    most CPU over `window` s, and at least `busy` s of it (stereo matching keeps it busy for
    seconds); sampled again while none is busy, for up to 10 windows."""
    procs = [p for p in stack.procs if p.name.startswith(f"{kind}-") and p.popen.poll() is None]
    for _ in range(10):
        before = {p.name: cpu_seconds(p.popen.pid) for p in procs}
        time.sleep(window)
        used = {p.name: cpu_seconds(p.popen.pid) - before[p.name] for p in procs}
        top = max(procs, key=lambda p: used[p.name])
        if used[top.name] >= busy:
            return top
    raise AssertionError(f"no {kind} worker is busy: {used}")


def until_reconstructing(event: dict) -> bool:
    return event["type"] == "state" and event["data"]["state"] == "RECONSTRUCTING"


def test_perception_worker_killed_mid_call_fails_over_then_none_left_fails(
    stack: Stack, http: httpx.Client
) -> None:
    job = submit(http, options=OPTIONS)
    seen = read_events(stack, job, until=until_reconstructing)
    victim = busiest(stack, "perception")
    os.kill(victim.popen.pid, signal.SIGKILL)
    rest = read_events(stack, job, after=seen[-1]["seq"], timeout=240)
    failover = [
        e["data"]
        for e in rest
        if e["type"] == "worker_failover" and e["data"]["kind"] == "perception"
    ]
    assert failover and f"perception-{failover[0]['worker']}" == victim.name, failover
    states = [e["data"]["state"] for e in rest if e["type"] == "state"]
    assert "DETECTING" in states  # the other worker reconstructed the same views
    final = rest[-1]["data"]
    assert final["state"] in ("DONE", "FAILED"), final
    if final["state"] == "FAILED":
        assert "perception" not in final["reason"], final

    # the last perception worker dies mid-call too: the job fails, saying so, without hanging
    job = submit(http, options=OPTIONS)
    seen = read_events(stack, job, until=until_reconstructing)
    last = busiest(stack, "perception")
    os.kill(last.popen.pid, signal.SIGKILL)
    t0 = time.time()
    rest = read_events(stack, job, after=seen[-1]["seq"], timeout=60)
    assert time.time() - t0 < 60
    final = rest[-1]["data"]
    assert final["state"] == "FAILED", final
    assert "perception" in final["reason"] and "none left" in final["reason"], final
    assert http.get("/healthz").status_code == 200  # the gateway itself is unharmed
