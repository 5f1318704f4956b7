"""Structured logs: the JSON lines, the log context, and a job id carried over real zenoh to a
worker node (in this process and in a `hyreach worker` process)."""

from __future__ import annotations

import asyncio
import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest

from hyreach.errors import LimitError
from hyreach.wire import pack, unpack
from workers.runtime import RemoteError, WorkerClient, WorkerNode, logs, open_session

ROOT = Path(__file__).resolve().parents[3]
JOB = "0123456789abcdef0123456789abcdef"


@pytest.fixture()
def restore_logging() -> Iterator[None]:
    """Undo `configure_logging` after the test (pytest's own handlers stay)."""
    root = logging.getLogger()
    level = root.level
    yield
    for h in [h for h in root.handlers if getattr(h, "_hyreach", False)]:
        root.removeHandler(h)
        h.close()
    root.setLevel(level)


def read_lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]


def test_a_line_is_one_json_object_with_the_fields(tmp_path: Path, restore_logging: None) -> None:
    out = tmp_path / "x.jsonl"
    logs.configure_logging("planning", "p1", log_file=out, console=False)
    log = logging.getLogger("test.logs")
    with logs.bound(job_id=JOB, stage="PLANNING", arm="arm0"):
        logs.event(log, "plan.done", cost=1.5, name="clash", pid=-1, waypoints=[1, 2])
    log.debug("not at INFO")
    try:
        raise ValueError("bad grid")
    except ValueError:
        log.exception("plan crashed on %s", "grid")
    first, second = read_lines(out)  # the DEBUG line is not written
    assert list(first)[:6] == ["ts", "level", "role", "pid", "logger", "msg"]
    offset = datetime.fromisoformat(first["ts"]).utcoffset()
    assert offset is not None and offset.total_seconds() == 0
    assert first["ts"].endswith("Z")
    assert first["level"] == "INFO" and first["role"] == "planning" and first["pid"] == os.getpid()
    assert first["msg"] == "plan.done" and first["logger"] == "test.logs"
    assert (first["job_id"], first["stage"], first["arm"]) == (JOB, "PLANNING", "arm0")
    assert first["worker"] == "planning/p1"
    assert first["cost"] == 1.5 and first["waypoints"] == [1, 2]
    assert first["name_"] == "clash"  # a LogRecord attribute's name does not break the call
    assert first["pid_"] == -1  # nor does a field overwrite the line's own
    assert "exc" not in first
    assert second["level"] == "ERROR" and second["msg"] == "plan crashed on grid"
    assert "job_id" not in second  # the block ended: the context went with it
    assert "ValueError: bad grid" in second["exc"]


def test_the_context_is_per_task_and_per_thread(tmp_path: Path, restore_logging: None) -> None:
    out = tmp_path / "x.jsonl"
    logs.configure_logging("gateway", log_file=out, console=False)
    log = logging.getLogger("test.logs")

    async def job(job_id: str) -> None:
        logs.bind(job_id=job_id)  # a task's own context
        await asyncio.sleep(0.01)
        logs.event(log, "job.step", mine=job_id)

    async def both() -> None:
        await asyncio.gather(job("a" * 32), job("b" * 32))
        logs.event(log, "after")

    asyncio.run(both())
    seen: list[str] = []

    def thread() -> None:
        seen.append(str(logs.context()))
        logs.event(log, "in.thread")

    with logs.bound(job_id=JOB):
        t = threading.Thread(target=thread)
        t.start()
        t.join()
    by = {(ln["msg"], ln.get("mine")): ln.get("job_id") for ln in read_lines(out)}
    assert by[("job.step", "a" * 32)] == "a" * 32 and by[("job.step", "b" * 32)] == "b" * 32
    assert by[("after", None)] is None and by[("in.thread", None)] is None
    assert seen == ["{}"]


def test_the_attachment_carries_only_safe_job_fields() -> None:
    assert logs.attachment() is None
    with logs.bound(job_id=JOB, stage="DETECTING", arm="arm0"):
        raw = logs.attachment()
    assert raw is not None and json.loads(raw) == {"job_id": JOB, "stage": "DETECTING"}
    assert logs.from_attachment(raw) == {"job_id": JOB, "stage": "DETECTING"}
    for bad in (b"", None, b"\xff", b"[1]", b'{"job_id": "a b\\n"}', b'{"job_id": 7}'):
        assert logs.from_attachment(bad) == {}


def test_configure_replaces_only_its_own_handlers(
    tmp_path: Path, restore_logging: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    root = logging.getLogger()
    foreign = logging.NullHandler()
    root.addHandler(foreign)
    try:
        monkeypatch.setenv(logs.LOG_DIR_ENV, str(tmp_path / "logs"))
        monkeypatch.setenv(logs.LOG_LEVEL_ENV, "warning")
        logs.configure_logging("control", "c1")
        handlers = logs.configure_logging("control", "c1")  # again: not twice
        assert sum(getattr(h, "_hyreach", False) for h in root.handlers) == len(handlers) == 2
        assert foreign in root.handlers and root.level == logging.WARNING
        logging.getLogger("test.logs").warning("to the file")
        (line,) = read_lines(tmp_path / "logs" / "control-c1.jsonl")
        assert line["msg"] == "to the file" and line["worker"] == "control/c1"
    finally:
        root.removeHandler(foreign)


def _wait_live(client: WorkerClient, wid: str, timeout: float = 10.0) -> None:
    t0 = time.time()
    while wid not in client.live() and time.time() - t0 < timeout:
        time.sleep(0.05)
    assert wid in client.live()


def test_a_node_logs_each_request_under_the_callers_job(
    hub: Any, tmp_path: Path, restore_logging: None
) -> None:
    out = tmp_path / "node.jsonl"
    logs.configure_logging("demo", log_file=out, console=False)
    _, settings = hub
    s1, sc = open_session(settings), open_session(settings)
    try:

        def fails(_data: bytes) -> bytes:
            raise LimitError("tau must be in 0..25")

        node = WorkerNode(
            s1,
            "demo",
            "w1",
            {"echo": lambda d: pack("echo", unpack(d)[1]), "fail": fails, "tick": lambda d: d},
            quiet=("tick",),
        )
        client = WorkerClient(sc, "demo")
        _wait_live(client, "w1")
        with logs.bound(job_id=JOB, stage="PLANNING"):
            client.call("echo", pack("q", {"i": 1}), timeout=5)
            client.call("tick", pack("q", {}), timeout=5)
            with pytest.raises(RemoteError):
                client.call("fail", pack("q", {}), timeout=5)
        client.call("echo", pack("q", {"i": 2}), timeout=5)  # no job: none in its lines
        node.close()
    finally:
        sc.close()
        s1.close()
    lines = read_lines(out)
    mine = [ln for ln in lines if ln.get("job_id") == JOB]
    assert [(ln["msg"], ln["verb"]) for ln in mine] == [
        ("verb.request", "echo"),
        ("verb.reply", "echo"),
        ("verb.request", "fail"),
        ("verb.reply", "fail"),
    ]  # the quiet verb is at DEBUG only
    assert all(ln["stage"] == "PLANNING" and ln["worker"] == "demo/w1" for ln in mine)
    ok, failed = mine[1], mine[3]
    assert ok["ok"] is True and ok["level"] == "INFO" and ok["duration_s"] >= 0
    assert failed["ok"] is False and failed["level"] == "WARNING"
    assert failed["error"] == "LimitError" and "tau" in failed["why"]
    rest = [ln for ln in lines if ln.get("verb") == "echo" and "job_id" not in ln]
    assert len(rest) == 2  # the call made outside the job
    assert {ln["msg"] for ln in lines} >= {"worker.up", "worker.down"}


def test_a_worker_process_writes_the_job_to_its_file(hub: Any, tmp_path: Path) -> None:
    """`hyreach worker planning` with HYREACH_LOG_DIR: its JSON lines, in its own file, carry
    the job id of the caller's context."""
    _, settings = hub
    env = {**os.environ, logs.LOG_DIR_ENV: str(tmp_path / "logs")}
    env.pop(logs.LOG_LEVEL_ENV, None)
    cmd = [sys.executable, "-m", "clients.cli.main", "worker", "planning", "--id", "lp1"]
    proc = subprocess.Popen(
        [*cmd, "--connect", settings.connect[0]],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    session = open_session(settings)
    try:
        client = WorkerClient(session, "planning")
        _wait_live(client, "lp1", 20)
        with logs.bound(job_id=JOB, stage="PLANNING"), pytest.raises(RemoteError) as err:
            client.call("plan", b"not a frame", timeout=10, worker_id="lp1")
        assert err.value.code == "bad_request"
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=10)
        assert proc.returncode == 0, stderr
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
        session.close()
    lines = read_lines(tmp_path / "logs" / "planning-lp1.jsonl")
    reply = [ln for ln in lines if ln["msg"] == "verb.reply" and ln.get("job_id") == JOB]
    assert len(reply) == 1, lines
    assert reply[0]["role"] == "planning" and reply[0]["worker"] == "planning/lp1"
    assert reply[0]["stage"] == "PLANNING" and reply[0]["error"] == "bad_request"
    assert reply[0]["pid"] == proc.pid
    assert b"verb.reply" in stderr  # a warning is on stderr too, as text
    assert not stderr.lstrip().startswith(b"{")
