"""The embedded deployment: a zenoh hub, the gateway (uvicorn) and workers, each its own
process, peers on loopback. `Stack` starts them, waits until the gateway sees every worker,
supervises them (`check`: a dead child is reported and restarted, a bounded number of times)
and stops them all (SIGINT, then SIGKILL after a grace period).

Logs: each child's stdout and stderr go to `<log_dir>/<name>.log`, its JSON lines
(`workers.runtime.logs`) to `<log_dir>/<name>.jsonl` (children get `HYREACH_LOG_DIR`); both
start empty with the stack and a restarted child appends. The supervisor's own events
(`child.started`, `child.exited`, `stack.ready`, `stack.stopped`) are logged too.

Threads: every child's math libraries get `StackSpec.threads` threads (one by default,
`child_environment`): the children share the cores, and a library that spreads each small
product over every core makes the children wait on each other when they compute at once
(docs/BENCHMARKS.md, "Math-library threads per child")."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from hyreach.errors import HyReachError
from workers.runtime import logs

log = logging.getLogger(__name__)
KINDS = ("perception", "planning", "control", "arm")


class StackError(HyReachError):
    """A process of the stack failed to start or the stack did not become ready in time."""


class ArmSpec(BaseModel):
    """One simulated arm node of the stack."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str = Field(pattern=r"^[A-Za-z0-9_\-]{1,64}$")
    backend: str = "pybullet"


class StackSpec(BaseModel):
    """What to run. Ports and endpoints are on 127.0.0.1. `arms` (when given) replaces the
    one arm `arm_id` on `backend`; `expose_truth` makes every arm serve the evaluation-only
    `truth` verb (the evaluation harness; never the default). `scene` is a scene name the arm
    nodes resolve in `scenes_dirs` (searched first), then the built-ins, or a scene file."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    hub_port: int = Field(7447, ge=1, le=65535)
    http_port: int = Field(8000, ge=1, le=65535)
    api_key: str = Field(min_length=8)
    db_path: Path = Path("out/gateway/hyreach.db")
    scene: str = "clutter"
    scenes_dirs: tuple[Path, ...] = ()
    backend: str = "pybullet"
    arm_id: str = "arm0"
    perception: int = Field(1, ge=0, description="0: none started (bring your own)")
    planning: int = Field(1, ge=0)
    control: int = Field(1, ge=0)
    log_dir: Path = Path("out/serve")
    arms: tuple[ArmSpec, ...] = ()
    expose_truth: bool = False
    max_restarts: int = Field(3, ge=0, description="restarts of one child within the window")
    restart_window_s: float = Field(60.0, gt=0)
    threads: int = Field(
        1,
        ge=1,
        le=256,
        description="math-library threads per child (OpenBLAS, OpenMP, MKL, torch, numba): "
        "the children share the machine's cores, and a library that spreads a small product "
        "over every core waits on the other children; a variable already set in the "
        "environment wins",
    )

    def arm_nodes(self) -> tuple[ArmSpec, ...]:
        return self.arms or (ArmSpec(id=self.arm_id, backend=self.backend),)

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.hub_port}"

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"


THREAD_VARIABLES = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)


def child_environment(
    spec: StackSpec, extra: dict[str, str], parent: Mapping[str, str] | None = None
) -> dict[str, str]:
    """The environment of a child: the `parent`'s (this process's by default), each of
    `THREAD_VARIABLES` it does not set at `spec.threads`, the log directory, then `extra`."""
    base = dict(os.environ if parent is None else parent)
    for name in THREAD_VARIABLES:
        base.setdefault(name, str(spec.threads))
    return {**base, logs.LOG_DIR_ENV: str(spec.log_dir.resolve()), **extra}


@dataclass
class Process:
    name: str
    popen: subprocess.Popen[bytes]
    log: Path
    args: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)
    deaths: list[float] = field(default_factory=list)  # monotonic times, for the restart bound


def _stderr(line: str) -> None:
    print(f"hyreach serve: {line}", file=sys.stderr, flush=True)


def describe_exit(code: int) -> str:
    """`code 1`, or `code -9 (SIGKILL)` for a child a signal ended."""
    if code < 0:
        with contextlib.suppress(ValueError):
            return f"code {code} ({signal.Signals(-code).name})"
    return f"code {code}"


@dataclass
class Stack:
    spec: StackSpec
    procs: list[Process] = field(default_factory=list)
    notify: Callable[[str], None] = _stderr  # one line per supervision event

    def _popen(
        self, log: Path, args: list[str], env: dict[str, str], mode: str
    ) -> subprocess.Popen[bytes]:
        with log.open(mode) as out:
            return subprocess.Popen(
                [sys.executable, *args],
                stdout=out,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=child_environment(self.spec, env),
                start_new_session=True,  # Ctrl-C reaches the supervisor, which stops each child
            )

    def _spawn(self, name: str, args: list[str], env: dict[str, str] | None = None) -> Process:
        self.spec.log_dir.mkdir(parents=True, exist_ok=True)
        log_file = self.spec.log_dir / f"{name}.log"
        (self.spec.log_dir / f"{name}.jsonl").unlink(missing_ok=True)  # the child appends
        p = Process(name, self._popen(log_file, args, env or {}, "wb"), log_file, args, env or {})
        self.procs.append(p)
        logs.event(log, "child.started", child=name, child_pid=p.popen.pid)
        return p

    def check(self) -> None:
        """Reap the children that died: each is reported (one line: which, its exit code) and
        restarted, at most `max_restarts` times within `restart_window_s`; one more death
        raises `StackError` with the reason (the caller stops the stack)."""
        s = self.spec
        for p in self.procs:
            code = p.popen.poll()
            if code is None:
                continue
            now = time.monotonic()
            p.deaths = [t for t in p.deaths if now - t < s.restart_window_s] + [now]
            n = len(p.deaths)
            what = f"{p.name} (pid {p.popen.pid}) exited with {describe_exit(code)}"
            gives_up = n > s.max_restarts
            logs.event(
                log,
                "child.exited",
                logging.ERROR if gives_up else logging.WARNING,
                child=p.name,
                child_pid=p.popen.pid,
                code=code,
                deaths=n,
                restart=not gives_up,
            )
            if gives_up:
                self.notify(f"{what}; giving up")
                raise StackError(
                    f"{p.name} exited {n} times within {s.restart_window_s:.0f} s (last with "
                    f"{describe_exit(code)}; at most {s.max_restarts} restarts); see {p.log}"
                )
            p.popen = self._popen(p.log, p.args, p.env, "ab")  # the log keeps the crash
            logs.event(log, "child.started", child=p.name, child_pid=p.popen.pid, restart=n)
            self.notify(
                f"{what}; restarted as pid {p.popen.pid} "
                f"({n}/{s.max_restarts} within {s.restart_window_s:.0f} s)"
            )

    def worker_args(self, kind: str, wid: str) -> list[str]:
        args = [
            "-m",
            "clients.cli.main",
            "worker",
            kind,
            "--id",
            wid,
            "--connect",
            self.spec.endpoint,
        ]
        if kind == "arm":
            backend = {a.id: a.backend for a in self.spec.arm_nodes()}.get(wid, self.spec.backend)
            args += ["--backend", backend, "--scene", self.spec.scene]
            for d in self.spec.scenes_dirs:
                args += ["--scenes-dir", str(d.resolve())]
            if self.spec.expose_truth:
                args.append("--expose-truth")
        return args

    def start_worker(self, kind: str, wid: str) -> Process:
        return self._spawn(f"{kind}-{wid}", self.worker_args(kind, wid))

    def start(self) -> Stack:
        s = self.spec
        self._spawn("hub", ["-m", "clients.cli.main", "zenoh-hub", "--listen", s.endpoint])
        time.sleep(0.3)
        env = {
            "HYREACH_API_KEY": s.api_key,
            "HYREACH_DB_PATH": str(s.db_path),
            "HYREACH_ZENOH__CONNECT": json.dumps([s.endpoint]),
        }
        self._spawn("gateway", ["-m", "server", "--port", str(s.http_port)], env)
        for arm in s.arm_nodes():
            self.start_worker("arm", arm.id)
        for kind, n in (
            ("perception", s.perception),
            ("planning", s.planning),
            ("control", s.control),
        ):
            for i in range(n):
                self.start_worker(kind, f"{kind[0]}{i + 1}")
        return self

    def expected(self) -> dict[str, int]:
        s = self.spec
        return {
            "arm": len(s.arm_nodes()),
            "perception": s.perception,
            "planning": s.planning,
            "control": s.control,
        }

    def wait_ready(self, timeout: float = 120.0) -> dict[str, list[str]]:
        """Block until GET /workers lists every started worker; raises `StackError` naming
        the process that died or what is still missing."""
        t0 = time.time()
        missing: dict[str, int] = self.expected()
        while time.time() - t0 < timeout:
            for p in self.procs:
                if p.popen.poll() is not None:
                    tail = p.log.read_text(errors="replace")[-2000:]
                    raise StackError(f"{p.name} exited with {p.popen.returncode}:\n{tail}")
            try:
                req = urllib.request.Request(
                    f"{self.spec.url}/workers", headers={"X-API-Key": self.spec.api_key}
                )
                with urllib.request.urlopen(req, timeout=2) as r:
                    live = json.loads(r.read())["workers"]
                missing = {k: n for k, n in self.expected().items() if len(live.get(k, [])) < n}
                if not missing:
                    logs.event(log, "stack.ready", workers=live, url=self.spec.url)
                    return dict(live)
            except OSError:
                pass
            time.sleep(0.25)
        raise StackError(f"not ready after {timeout:.0f} s; still missing {missing}")

    def stop(self, grace: float = 8.0) -> None:
        """SIGINT every process (the gateway first, so running jobs end "interrupted" and
        their arm is halted; the hub last), then SIGKILL what is left."""
        order = sorted(self.procs, key=lambda p: (p.name != "gateway", p.name == "hub"))
        for p in order:
            if p.popen.poll() is None:
                p.popen.send_signal(signal.SIGINT)
                if p.name == "gateway":
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        p.popen.wait(grace)
        deadline = time.time() + grace
        for p in order:
            try:
                p.popen.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait(5)
        logs.event(log, "stack.stopped", children=[p.name for p in order])
        self.procs.clear()

    def __enter__(self) -> Stack:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
