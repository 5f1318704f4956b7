"""`hyreach serve` as a real process tree (hub, gateway, a planning worker, a rigid-only arm):
every process listens on loopback only, and the supervisor notices a dead child, reports it,
restarts it, and past its restart bound stops the stack and exits non-zero with the reason. A
bad flag is one line naming it, before anything starts."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import psutil
import pytest

from clients.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
KEY = "test-key-0123456789"
LOOPBACK = {"127.0.0.1", "::1"}

pytestmark = pytest.mark.timeout(240)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _until(cond: Callable[[], object], timeout: float, what: str) -> object:
    t0 = time.time()
    while time.time() - t0 < timeout:
        got = cond()
        if got:
            return got
        time.sleep(0.2)
    raise AssertionError(f"not within {timeout:.0f} s: {what}")


@dataclass
class Serve:
    proc: subprocess.Popen[bytes]
    url: str
    stderr: Path
    seen: list[psutil.Process]  # every child seen, for the cleanup

    def children(self) -> dict[str, psutil.Process]:
        """The live children by their `Stack` name ("hub", "gateway", "planning-p1", ...)."""
        out: dict[str, psutil.Process] = {}
        for c in psutil.Process(self.proc.pid).children():
            try:
                if c.status() == psutil.STATUS_ZOMBIE:
                    out.setdefault("<defunct>", c)
                    continue
                argv = c.cmdline()
            except psutil.NoSuchProcess:
                continue
            if all(c.pid != p.pid for p in self.seen):
                self.seen.append(c)
            if "zenoh-hub" in argv:
                out["hub"] = c
            elif "server" in argv:
                out["gateway"] = c
            elif "worker" in argv:
                out[f"{argv[argv.index('worker') + 1]}-{argv[argv.index('--id') + 1]}"] = c
        return out

    def log(self) -> str:
        return self.stderr.read_text(errors="replace")


@pytest.fixture()
def serve(tmp_path: Path) -> Iterator[Serve]:
    port, hub = _free_port(), _free_port()
    env = {**os.environ, "HOME": str(tmp_path), "HYREACH_API_KEY": KEY}  # state file: tmp
    env.pop("HYREACH_ZENOH__LISTEN", None)
    out, err = tmp_path / "serve.out", tmp_path / "serve.err"
    with out.open("wb") as o, err.open("wb") as e:
        proc = subprocess.Popen(
            [
                *(sys.executable, "-m", "clients.cli.main", "serve", "--port", str(port)),
                *("--hub-port", str(hub), "--db", str(tmp_path / "jobs.db")),
                *("--logs", str(tmp_path / "logs"), "--backend", "rigid-only"),
                *("--perception", "0", "--control", "0", "--planning", "1"),
            ],
            cwd=ROOT,
            env=env,
            stdout=o,
            stderr=e,
            stdin=subprocess.DEVNULL,
        )
    s = Serve(proc, f"http://127.0.0.1:{port}", err, [])
    try:
        _until(
            lambda: out.read_text().strip() or proc.poll() is not None, 180, "hyreach serve ready"
        )
        assert proc.poll() is None, s.log()
        assert json.loads(out.read_text())["workers"]["planning"] == ["p1"]
        s.children()
        yield s
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        for child in s.seen:  # nothing outlives the test, whatever the stack did
            with contextlib.suppress(psutil.NoSuchProcess):
                child.kill()  # (psutil checks it is still the same process)


def _workers(s: Serve) -> dict[str, list[str]]:
    r = httpx.get(f"{s.url}/workers", headers={"X-API-Key": KEY}, timeout=5)
    workers: dict[str, list[str]] = r.json()["workers"]
    return workers


def _restarted(s: Serve, dead: psutil.Process) -> psutil.Process:
    """The planning worker that replaces `dead`."""

    def new() -> psutil.Process | None:
        p = s.children().get("planning-p1")
        return p if p is not None and p.pid != dead.pid else None

    found = _until(new, 30, "a new planning worker")
    assert isinstance(found, psutil.Process)
    return found


def test_every_process_listens_on_loopback_only(serve: Serve) -> None:
    kids = serve.children()
    assert set(kids) == {"hub", "gateway", "arm-arm0", "planning-p1"}
    for name, p in kids.items():
        socks = [
            (c.laddr.ip, c.laddr.port)
            for c in p.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN or (c.type == socket.SOCK_DGRAM and not c.raddr)
        ]
        assert socks, f"{name} listens nowhere"  # a peer listens (on loopback) for its peers
        assert all(ip in LOOPBACK for ip, _ in socks), (name, socks)


def test_a_dead_child_is_restarted_until_the_bound(serve: Serve) -> None:
    old = serve.children()["planning-p1"]
    old.kill()  # kill -9
    new = _restarted(serve, old)
    assert not psutil.pid_exists(old.pid)  # reaped, not left <defunct>
    assert "<defunct>" not in serve.children()
    _until(lambda: _workers(serve).get("planning") == ["p1"], 60, "p1 live again")
    ready = httpx.get(f"{serve.url}/readyz", timeout=5)
    # this stack runs no perception or control worker, so /readyz is 503 naming those kinds;
    # the planning worker is live again
    body = ready.json()
    assert body["checks"]["workers.planning"] and "planning" not in body["missing"], ready.text
    assert ready.status_code == (200 if not body["missing"] else 503)
    lines = [ln for ln in serve.log().splitlines() if "planning-p1" in ln]
    assert len(lines) == 1 and f"pid {old.pid}" in lines[0] and "-9 (SIGKILL)" in lines[0], lines
    # three restarts within the minute are allowed (the default bound); the fourth death ends it
    for _ in range(2):
        new.kill()
        new = _restarted(serve, new)
    new.kill()
    rc = serve.proc.wait(60)
    log = serve.log()
    assert rc != 0, log
    assert "planning-p1 exited 4 times within 60 s" in log, log
    assert sum("planning-p1" in ln and "exited with" in ln for ln in log.splitlines()) == 4, log
    assert not [p for p in serve.seen if p.is_running()]  # the whole stack stopped


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["--threads", "0"], "--threads: Input should be greater than or equal to 1 (got 0)"),
        (["--port", "70000"], "--port: Input should be less than or equal to 65535 (got 70000)"),
        (["--restart-window", "0"], "--restart-window: Input should be greater than 0"),
        (["--api-key", "secret"], "--api-key (or HYREACH_API_KEY): String should have at least"),
    ],
)
def test_a_bad_serve_flag_is_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str], says: str
) -> None:
    logs = tmp_path / "logs"
    assert main(["serve", *flags, "--logs", str(logs)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"hyreach: error: {says}"), err
    assert "secret" not in err  # a refused key is never echoed
    assert not logs.exists()  # nothing was started
