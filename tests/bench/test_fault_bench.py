"""The fault bench's bookkeeping without a stack (the faults themselves run in
tests/server/test_faults.py): a gateway port served by another process is caught, an event
stream with a gap or without its final event is named, and the table counts what it says."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from bench.fault_bench import Record, _stream_problem, check_own_gateway, table
from server.schemas import ReachEvent
from server.stack import StackError


@dataclass
class _Proc:
    name: str
    popen: subprocess.Popen[bytes]


@dataclass
class _Spec:
    http_port: int


@dataclass
class _Stack:
    spec: _Spec
    procs: list[_Proc] = field(default_factory=list)


def _spawn(code: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)


@pytest.fixture()
def listener() -> Iterator[tuple[int, subprocess.Popen[bytes]]]:
    """A process listening on a free loopback port (it says so on stdout)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    code = (
        "import socket, time\n"
        f"s = socket.socket(); s.bind(('127.0.0.1', {port})); s.listen()\n"
        "print('up', flush=True); time.sleep(60)\n"
    )
    proc = _spawn(code)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"up"
        yield port, proc
    finally:
        proc.kill()
        proc.wait(5)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_gateway_port_taken_by_another_process_is_caught(
    listener: tuple[int, subprocess.Popen[bytes]],
) -> None:
    port, owner = listener
    check_own_gateway(_Stack(_Spec(port), [_Proc("gateway", owner)]))  # type: ignore[arg-type]
    other = _spawn("import time; time.sleep(60)")
    try:
        with pytest.raises(StackError, match=str(port)):
            check_own_gateway(_Stack(_Spec(port), [_Proc("gateway", other)]))  # type: ignore[arg-type]
    finally:
        other.kill()
        other.wait(5)


def _events(seqs: list[int], last: str = "final") -> list[ReachEvent]:
    now = time.time()
    return [
        ReachEvent(job_id="j", seq=s, time=now, type=last if i == len(seqs) - 1 else "view")
        for i, s in enumerate(seqs)
    ]


def test_a_stream_with_a_gap_or_without_its_end_is_named() -> None:
    assert _stream_problem("j", 3, _events([1, 2, 3])) is None
    assert "not 1..4" in str(_stream_problem("j", 4, _events([1, 2, 4])))
    assert "final" in str(_stream_problem("j", 3, _events([1, 2, 3], last="view")))


def test_the_table_counts_each_fault() -> None:
    ended = {"state": "FAILED", "reason": "interrupted", "ready_s": 14.0, "store_ok": True}
    rows = [
        Record(
            "gateway", 0, "a", terminal_s=8.0, halted=True, halt_s=0.1, next_state="DONE", **ended
        ),
        Record("gateway", 1, "b", terminal_s=9.0, halt_s=10.4, next_state="FAILED", **ended),
        Record("gateway", 2, "", error="RuntimeError: no path"),
    ]
    line = next(ln for ln in table(rows).splitlines() if ln.startswith("| kill -9 gateway"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "3"  # injections
    assert cells[2] == "FAILED 2; 1 not measured"
    assert cells[3] == "8.50 / 9.00"  # time to terminal state
    assert cells[4] == "1/3"  # arm halted
    assert cells[-2:] == ["1/3", "2/3"]  # next reach DONE, store intact
