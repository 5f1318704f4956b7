"""Faults injected into a running reach (issue 18): one `hyreach serve`-like stack (a zenoh hub,
the gateway, one perception, planning and control worker, a simulated PyBullet arm in `open`,
every process its own, on loopback) supervised the way `hyreach serve` supervises it (a dead
child is restarted, polled twice a second). Each fault is injected into a reach in progress,
`--reps` times, the faults interleaved; for each injection:

- time to terminal state: from the injection to the job's terminal `state` event (the
  gateway's own event time; after a gateway kill that event is written by the restarted one);
- arm halted: the last motion the arm publishes comes within `HALT_S` of the injection (0: it
  was not moving) and, once the job has ended, the arm publishes no motion for `STILL_S` and
  its `joints` reading does not change across that window;
- owner token gone: the time from the injection to the job's owner token (its lease on the
  arm, `workers.runtime.lease`) seen dropping;
- next reach: a reach on the same arm right after (once the stack is ready again) ends DONE;
- store intact: every job the store held before the injection is still listed, in the same
  state, and its event stream replays the same events (seq 1..last_seq, ending `final`); the
  faulted job's stream is gap-free and ends `final` too.

    python -m bench.fault_bench [--reps 10] [--faults NAME,...] [--out FILE] [--no-write]

The reaches use cheap settings that are still a whole reach (`OPTIONS`: 8 initial views, one
extra round, touch goals first, 2 s planning budget, 2 attempts). Prints a markdown table,
writes the per-injection records as JSON (`--out`) and the section "faults" of
docs/BENCHMARKS.md."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from bench.report import machine_line, pct, write_section
from clients.python import HyReachClient
from server.schemas import ReachEvent
from server.stack import Stack, StackError, StackSpec
from workers.arm.messages import unpack_state
from workers.arm.node import state_key
from workers.arm.proxy import ZenohArm
from workers.runtime.session import ZenohSettings, open_session

KEY = "fault-bench-key-0123"
GOAL = "the red apple"
SCENE = "open"
ARM = "arm0"
OPTIONS: dict[str, Any] = {
    "views": 8,
    "explore_rounds": 1,
    "plan_attempts": 2,
    "time_budget": 2.0,
    "approach": "touch",
}
TERMINAL = ("DONE", "FAILED", "CANCELLED")
OWNERS = "hyreach/owners/**"  # the jobs' owner tokens (workers.runtime.lease)
STILL_S = 1.5  # the window over which a halted arm must not move
JOINT_TOL = 1e-4  # rad, kPa: two readings of a still arm agree within this
REACH_S = 600.0  # the longest a reach may take here
READY_S = 240.0  # the longest the stack may take to be ready again after a restart
HALT_S = 2.0  # the arm's last motion comes this soon after the injection, or it did not halt


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def bench_spec(tmp: Path, perception: int = 1, planning: int = 1, control: int = 1) -> StackSpec:
    """The stack: `hyreach serve`'s defaults (one worker of each kind, one PyBullet arm) on
    free loopback ports, scene `open`; restarts bounded loosely (a child is killed on purpose
    once per round of faults)."""
    return StackSpec(
        hub_port=_port(),
        http_port=_port(),
        api_key=KEY,
        db_path=tmp / "jobs.db",
        scene=SCENE,
        arm_id=ARM,
        perception=perception,
        planning=planning,
        control=control,
        log_dir=tmp / "logs",
        max_restarts=10,
    )


def _listening_inodes(port: int) -> set[str]:
    """The socket inodes listening on TCP `port` (IPv4 and IPv6), from /proc/net."""
    found: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 9 and f[3] == "0A" and int(f[1].rsplit(":", 1)[1], 16) == port:
                found.add(f[9])  # state 0A: LISTEN; field 9: the inode
    return found


def check_own_gateway(stack: Stack) -> None:
    """Raise `StackError` unless the socket listening on the stack's HTTP port is the stack's
    own gateway's. Its port was free when picked but is bound only once the gateway has started
    (seconds later): another process may have taken it meanwhile, and `Stack.wait_ready` takes
    any server that answers `/workers` with the key for the gateway (tests share one key).
    Linux (/proc); elsewhere nothing is checked."""
    if not Path("/proc/net/tcp").exists():
        return
    port = stack.spec.http_port
    pid = next(p.popen.pid for p in stack.procs if p.name == "gateway")
    listening = _listening_inodes(port)
    ours: set[str] = set()
    for fd in Path(f"/proc/{pid}/fd").glob("*"):
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            ours.add(target[8:-1])
    if not listening or not listening <= ours:
        raise StackError(
            f"port {port} is not served by the stack's gateway (pid {pid}): another process "
            "took it between picking it and the gateway binding it"
        )


class ArmWatch:
    """The arm as anyone on the zenoh network sees it: its state publications (the motion
    ones: "reset", "moved", "stopped", with the time each arrived) and its `joints` reading."""

    def __init__(self, session: zenoh.Session, arm_id: str) -> None:
        self.motions: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self.session = session
        self.owners: list[tuple[float, str, str]] = []  # (time, PUT/DELETE, owner key)
        self._sub = session.declare_subscriber(state_key(arm_id), self._on_state)
        self._owners = session.liveliness().declare_subscriber(OWNERS, self._on_owner)
        self.proxy = ZenohArm(session, arm_id)  # no owner: readings only

    def _on_owner(self, sample: zenoh.Sample) -> None:
        kind = "DELETE" if sample.kind == zenoh.SampleKind.DELETE else "PUT"
        with self._lock:
            self.owners.append((time.time(), kind, str(sample.key_expr)))

    def owner_dropped(self, job_id: str, since: float) -> float | None:
        """When the owner token of job `job_id` was seen dropping after `since`."""
        with self._lock:
            return next(
                (
                    t
                    for t, k, key in self.owners
                    if k == "DELETE" and key.endswith(job_id) and t >= since
                ),
                None,
            )

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            event, _, _ = unpack_state(sample.payload.to_bytes())
        except Exception:  # a malformed publication is no motion
            return
        if event != "idle":
            with self._lock:
                self.motions.append((time.time(), event))

    def motions_between(self, t0: float, t1: float) -> list[tuple[float, str]]:
        with self._lock:
            return [m for m in self.motions if t0 <= m[0] <= t1]

    def reading(self) -> np.ndarray:
        js = self.proxy.joint_state()
        return np.r_[js.positions, js.pressures].astype(float)

    def still(self, window: float = STILL_S) -> tuple[bool, str]:
        """Whether the arm stays still for `window` s from now: no motion published and the
        same joint reading at both ends."""
        t0 = time.time()
        before = self.reading()
        time.sleep(window)
        after = self.reading()
        moved = self.motions_between(t0, time.time())
        drift = float(np.max(np.abs(after - before)))
        if moved:
            return False, f"published {[e for _, e in moved]} while it should be still"
        if drift > JOINT_TOL:
            return False, f"joint reading changed by {drift:.2e} while it should be still"
        return True, ""

    def close(self) -> None:
        self.proxy.close()
        self._owners.undeclare()
        self._sub.undeclare()


class Supervisor:
    """`hyreach serve`'s supervision: `Stack.check` twice a second (restarting dead
    children), in a thread; the restarts are counted."""

    def __init__(self, stack: Stack) -> None:
        self.stack = stack
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="supervisor", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            try:
                with self._lock:
                    self.stack.check()
            except BaseException as exc:  # the stack is past its restart bound
                self.error = exc
                return

    @contextmanager
    def paused(self) -> Iterator[None]:
        with self._lock:
            yield

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


@dataclass
class Rig:
    """The running stack and what the bench watches it with."""

    stack: Stack
    client: HyReachClient
    watch: ArmWatch
    supervisor: Supervisor

    def submit(self) -> str:
        return self.client.reach(GOAL, arm_id=ARM, scene=SCENE, options=OPTIONS).id

    def follow(
        self,
        job_id: str,
        after: int = 0,
        until: Callable[[ReachEvent], bool] | None = None,
        deadline: float = 120.0,
    ) -> list[ReachEvent]:
        """The job's events after `after` until the final one (or `until`), reconnecting
        through outages of up to `deadline` s (the Python client's own retry)."""
        out: list[ReachEvent] = []
        for ev in self.client.events(job_id, after=after, deadline=deadline):
            out.append(ev)
            if until is not None and until(ev):
                break
        return out

    def kill(self, name: str) -> float:
        """kill -9 of the stack's process `name`; the injection's time. The supervisor
        restarts it."""
        with self.supervisor.paused():  # not between reading the pid and the kill
            proc = next(p for p in self.stack.procs if p.name == name)
            t = time.time()
            os.kill(proc.popen.pid, signal.SIGKILL)
        return t

    def free_held_arm(self, reason: str) -> str:
        """The arm refuses every reach: it still follows an owner that is gone. Whether a
        liveliness query still finds that owner's token, then the arm node restarted (kill -9,
        the supervisor restarts it) so that the run can go on; what was done, for the record."""
        owner = reason.split("is held by ", 1)[1].split(";", 1)[0].strip()
        replies = list(self.watch.session.liveliness().get(owner, timeout=2.0))
        seen = any(r.ok is not None for r in replies)
        name = f"arm-{ARM}"
        old = next(p.popen.pid for p in self.stack.procs if p.name == name)
        t = self.kill(name)
        while next(p.popen.pid for p in self.stack.procs if p.name == name) == old:
            time.sleep(0.1)  # until the supervisor has restarted it
        time.sleep(1.0)  # the killed node's token gone from the gateway's view
        self.wait_ready()
        return (
            f"the arm stayed held by {owner}, whose gateway was gone (a liveliness query "
            f"{'still finds' if seen else 'no longer finds'} its token); the bench restarted "
            f"the arm node ({time.time() - t:.0f} s) to go on"
        )

    def wait_ready(self) -> float:
        """Until every process runs and the gateway sees every worker; the time it is."""
        t0 = time.time()
        while True:
            if self.supervisor.error is not None:
                raise self.supervisor.error
            with self.supervisor.paused():
                dead = [p.name for p in self.stack.procs if p.popen.poll() is not None]
            if not dead:
                try:
                    self.stack.wait_ready(5)
                    return time.time()
                except Exception:
                    pass
            if time.time() - t0 > READY_S:
                raise TimeoutError(f"the stack was not ready again within {READY_S:.0f} s")
            time.sleep(0.25)


def _state(name: str) -> Callable[[ReachEvent], bool]:
    return lambda e: e.type == "state" and e.data.get("state") == name


def _first_waypoint(e: ReachEvent) -> bool:
    return e.type == "waypoint"


@dataclass
class Injection:
    """A fault injected: the job it hit, when, the last event seen before, and (for
    cancel-then-resubmit) the reach submitted right after."""

    job_id: str
    at: float
    seen: int
    next_job: str | None = None
    kind: str | None = None  # the worker kind killed, if any


def _submit_until(rig: Rig, until: Callable[[ReachEvent], bool], what: str) -> tuple[str, int]:
    """A reach followed until `until`; its id and the last event's seq."""
    job = rig.submit()
    seen = rig.follow(job, until=until, deadline=REACH_S)
    if seen[-1].type == "final":
        raise RuntimeError(f"the reach ended before {what}: {seen[-1].data}")
    return job, seen[-1].seq


def _kill_worker(kind: str, until: Callable[[ReachEvent], bool], what: str, delay: float):
    def inject(rig: Rig) -> Injection:
        job, seq = _submit_until(rig, until, what)
        time.sleep(delay)  # the call is on its way
        name = next(p.name for p in rig.stack.procs if p.name.startswith(f"{kind}-"))
        return Injection(job, rig.kill(name), seq, kind=kind)

    return inject


def _kill_gateway(rig: Rig) -> Injection:
    job, seq = _submit_until(rig, _first_waypoint, "its path")
    return Injection(job, rig.kill("gateway"), seq)


def _cancel_resubmit(rig: Rig) -> Injection:
    job, seq = _submit_until(rig, _first_waypoint, "its path")
    t = time.time()
    rig.client.cancel(job)
    return Injection(job, t, seq, next_job=rig.submit())  # at once, on the same arm


def _arm_stop(rig: Rig) -> Injection:
    job, seq = _submit_until(rig, _first_waypoint, "its path")
    t = time.time()
    rig.client.stop_arm(ARM)
    return Injection(job, t, seq)


FAULTS: dict[str, tuple[str, Callable[[Rig], Injection]]] = {
    "perception": (
        "kill -9 perception worker (reconstructing)",
        _kill_worker("perception", _state("RECONSTRUCTING"), "RECONSTRUCTING", 0.3),
    ),
    "planning": (
        "kill -9 planning worker (planning)",
        _kill_worker("planning", _state("PLANNING"), "PLANNING", 0.0),
    ),
    "control": (
        "kill -9 control worker (mid-path)",
        _kill_worker("control", _first_waypoint, "its path", 0.0),
    ),
    "gateway": ("kill -9 gateway (mid-path)", _kill_gateway),
    "cancel": ("cancel, resubmit at once (mid-path)", _cancel_resubmit),
    "stop": (f"POST /arms/{ARM}/stop (mid-path)", _arm_stop),
}


def _digest(events: list[ReachEvent]) -> str:
    blob = json.dumps([e.model_dump(mode="json") for e in events], sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()


def _stream_problem(job_id: str, last_seq: int, events: list[ReachEvent]) -> str | None:
    seqs = [e.seq for e in events]
    if seqs != list(range(1, last_seq + 1)):
        return f"job {job_id}: events {seqs[:3]}..{seqs[-3:]} are not 1..{last_seq}"
    if not events or events[-1].type != "final":
        return f"job {job_id}: its stream does not end with 'final'"
    return None


class StoreAudit:
    """What the job store held: each ended job's state, reason, last_seq and the digest of
    its replayed event stream."""

    def __init__(self, client: HyReachClient) -> None:
        self.client = client
        self.known: dict[str, tuple[str, str, int, str]] = {}

    def _listing(self) -> dict[str, tuple[str, str, int]]:
        out: dict[str, tuple[str, str, int]] = {}
        offset = 0
        while True:
            page = self.client.jobs(offset=offset, limit=200)
            for j in page.items:
                out[j.id] = (j.state.value, j.reason, j.last_seq)
            offset += len(page.items)
            if offset >= page.total or not page.items:
                return out

    def _replay(self, job_id: str) -> list[ReachEvent]:
        return list(self.client.events(job_id, deadline=30.0))

    def check(self, must_end: tuple[str, ...] = ()) -> str | None:
        """None when every job known before is unchanged (and each of `must_end` has a
        whole stream); else what was lost. Learns the jobs that ended since."""
        listing = self._listing()
        for job_id, (state, reason, last, digest) in self.known.items():
            now = listing.get(job_id)
            if now is None:
                return f"job {job_id} is no longer listed"
            if now != (state, reason, last):
                return f"job {job_id} changed from {(state, reason, last)} to {now}"
            if _digest(self._replay(job_id)) != digest:
                return f"job {job_id}: its replayed events changed"
        for job_id, (state, reason, last) in listing.items():
            if state not in TERMINAL or job_id in self.known:
                continue
            events = self._replay(job_id)
            problem = _stream_problem(job_id, last, events)
            if problem is not None and job_id in must_end:
                return problem
            self.known[job_id] = (state, reason, last, _digest(events))
        missing = [j for j in must_end if j not in self.known]
        if missing:
            return f"jobs {missing} have not ended (or are not listed)"
        return None


@dataclass
class Record:
    fault: str
    rep: int
    job_id: str
    state: str = ""
    reason: str = ""
    terminal_s: float | None = None
    landed: bool = True
    halted: bool = False
    halt_s: float | None = None
    halt_note: str = ""
    owner_drop_s: float | None = None  # injection to the job's owner token seen dropping
    ready_s: float | None = None
    next_job: str = ""
    next_state: str = ""
    next_reason: str = ""
    store_ok: bool = False
    store_note: str = ""
    error: str = ""
    recovery: str = ""  # what the bench had to do to go on after this injection


def _terminal(events: list[ReachEvent]) -> ReachEvent | None:
    return next((e for e in events if e.type == "state" and e.data.get("state") in TERMINAL), None)


def _before_next(rig: Rig, inj: Injection) -> list[tuple[float, str]]:
    """The arm's motions from a cancel to the next reach's reset of it (the first thing that
    reach does), waiting for that reset at most `REACH_S`."""
    t0 = time.time()
    while time.time() - t0 < REACH_S:
        moves = rig.watch.motions_between(inj.at, time.time())
        resets = [i for i, m in enumerate(moves) if m[1] == "reset"]
        if resets:
            return moves[: resets[0]]
        time.sleep(0.1)
    raise TimeoutError("the reach submitted after the cancel never reset the arm")


def run_fault(rig: Rig, audit: StoreAudit, name: str, rep: int) -> Record:
    """Inject fault `name` into a reach, then measure (see the module docstring)."""
    _, inject = FAULTS[name]
    inj = inject(rig)
    rec = Record(name, rep, inj.job_id)
    rest = rig.follow(inj.job_id, after=inj.seen, deadline=REACH_S)
    end = _terminal(rest)
    final = rest[-1] if rest and rest[-1].type == "final" else None
    if end is None or final is None:
        rec.error = "the faulted job's stream ended without a terminal state"
        return rec
    rec.state, rec.reason = str(end.data["state"]), str(end.data.get("reason", ""))
    rec.terminal_s = round(end.time - inj.at, 3)
    if inj.kind is not None:  # did the kill hit a call in progress?
        rec.landed = inj.kind in rec.reason or any(
            e.type == "worker_failover" and e.data.get("kind") == inj.kind for e in rest
        )
    if inj.next_job is None:
        still, rec.halt_note = rig.watch.still()
        moves = rig.watch.motions_between(inj.at, time.time())
    else:  # the next reach has the arm already: the cancelled motion ended before it began
        still, moves = True, _before_next(rig, inj)
    rec.halt_s = round(moves[-1][0] - inj.at, 3) if moves else 0.0
    rec.halted = still and rec.halt_s <= HALT_S
    if still and not rec.halted:
        rec.halt_note = f"the arm moved on for {rec.halt_s:.1f} s after the injection"
    dropped = rig.watch.owner_dropped(inj.job_id, inj.at)
    rec.owner_drop_s = None if dropped is None else round(dropped - inj.at, 3)
    rec.ready_s = round(rig.wait_ready() - inj.at, 3)
    nxt = inj.next_job or rig.submit()
    events = rig.follow(nxt, deadline=REACH_S)
    rec.next_job = nxt
    last = events[-1] if events else None
    if last is not None and last.type == "final":
        rec.next_state = str(last.data.get("state", ""))
        rec.next_reason = str(last.data.get("reason", ""))
    problem = audit.check(must_end=(inj.job_id, nxt))
    rec.store_ok, rec.store_note = problem is None, problem or ""
    if "is held by" in rec.next_reason:
        rec.recovery = rig.free_held_arm(rec.next_reason)
    return rec


@contextmanager
def rig_up(tmp: Path) -> Iterator[Rig]:
    stack = Stack(bench_spec(tmp), notify=lambda line: print(f"  [stack] {line}", flush=True))
    stack.start()
    session = watch = supervisor = None
    try:
        stack.wait_ready(300)
        check_own_gateway(stack)
        session = open_session(ZenohSettings(connect=(stack.spec.endpoint,)))
        watch = ArmWatch(session, ARM)
        supervisor = Supervisor(stack)
        with HyReachClient(stack.spec.url, KEY) as client:
            yield Rig(stack, client, watch, supervisor)
    finally:
        if supervisor is not None:
            supervisor.close()
        if watch is not None:
            watch.close()
        if session is not None:
            session.close()
        stack.stop()


def _generic(text: str) -> str:
    """`text` with job, owner and gateway ids left out (the same failure reads the same)."""
    return re.sub(r"\b[0-9a-f]{12,32}\b", "…", text)


def _fmt(values: list[float]) -> str:
    return f"{pct(values, 50):.2f} / {max(values):.2f}" if values else "-"


def _row(label: str, rs: list[Record]) -> str:
    ok = [r for r in rs if not r.error]
    states: dict[str, int] = {}
    for r in ok:
        states[r.state] = states.get(r.state, 0) + 1
    ended = ", ".join(f"{s} {n}" for s, n in sorted(states.items())) or "-"
    missed = sum(not r.landed for r in ok)
    if missed:
        ended += f" ({missed} after the call it aimed at had returned)"
    if len(rs) > len(ok):
        ended += f"; {len(rs) - len(ok)} not measured"
    terminal = [r.terminal_s for r in ok if r.terminal_s is not None]
    halt = [r.halt_s for r in ok if r.halt_s is not None]
    token = [r.owner_drop_s for r in ok if r.owner_drop_s is not None]
    ready = [r.ready_s for r in ok if r.ready_s is not None]
    n = len(rs)
    return (
        f"| {label} | {n} | {ended} | {_fmt(terminal)} | {sum(r.halted for r in ok)}/{n} "
        f"| {_fmt(halt)} | {_fmt(token)} | {f'{pct(ready, 50):.1f}' if ready else '-'} "
        f"| {sum(r.next_state == 'DONE' for r in ok)}/{n} | {sum(r.store_ok for r in ok)}/{n} |"
    )


def table(records: list[Record]) -> str:
    lines = [
        "| fault | n | ended | time to terminal state p50 / max (s) | arm halted "
        "| last motion after injection p50 / max (s) | owner token gone p50 / max (s) "
        "| ready again p50 (s) | next reach DONE | store intact |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, (label, _) in FAULTS.items():
        rs = [r for r in records if r.fault == name]
        if rs:
            lines.append(_row(label, rs))
    return "\n".join(lines)


def reasons(records: list[Record]) -> str:
    """The distinct ways the faulted jobs and the next reaches ended, per fault."""
    out = []
    for name, (label, _) in FAULTS.items():
        rs = [r for r in records if r.fault == name]
        if not rs:
            continue
        seen = sorted(
            {_generic(f"{r.state}: {r.reason}" if r.reason else r.state) for r in rs if r.state}
        )
        bad = sorted(
            {
                _generic(f"{r.next_state}: {r.next_reason}")
                for r in rs
                if r.next_state != "DONE" and r.next_job
            }
        )
        notes = sorted(
            {_generic(n) for r in rs for n in (r.halt_note, r.store_note, r.error, r.recovery)}
            - {""}
        )
        line = f"- {label}: " + "; ".join(seen)
        if bad:
            line += f". Next reach not DONE: {'; '.join(bad)}"
        if notes:
            line += f". Notes: {'; '.join(notes)}"
        out.append(line)
    return "\n".join(out)


def section(records: list[Record], reps: int, wall_s: float, command: str) -> str:
    return "\n".join(
        [
            "## Faults (issue 18)",
            "",
            machine_line(),
            "",
            f"`{command}`: {reps} injection(s) of each fault into a reach in progress, the faults "
            f"interleaved, on one `hyreach serve`-like stack (hub, gateway, one perception, "
            f"planning and control worker, a PyBullet arm in `{SCENE}`; dead children restarted "
            f"by the same supervision as `hyreach serve`); {wall_s / 60:.0f} min in all. Reaches: "
            f'"{GOAL}" with `{json.dumps(OPTIONS)}`.',
            "",
            "Time to terminal state: injection to the job's terminal `state` event. Arm halted: "
            f"its last motion published within {HALT_S:g} s of the injection and, once the job "
            f"ended, no motion published and the same `joints` reading for {STILL_S:g} s. Last "
            "motion: injection to the last motion the arm published (a waypoint in flight when "
            "its driver died ends first). Owner token gone: injection to the job's owner token "
            "(its lease on the arm) seen dropping. Ready again: injection to every process up and "
            "every worker seen by the gateway. Next reach: a reach on the same arm once ready "
            "(cancel: the one submitted at once). Store intact: every job stored before is "
            "still listed, unchanged, and replays the same events; the faulted job's stream "
            "is gap-free and ends `final`.",
            "",
            table(records),
            "",
            "How they ended:",
            "",
            reasons(records),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--reps", type=int, default=10, help="injections of each fault")
    ap.add_argument("--faults", default=",".join(FAULTS), help=f"of {','.join(FAULTS)}")
    ap.add_argument("--out", type=Path, default=Path("out/fault_bench.json"))
    ap.add_argument("--no-write", action="store_true", help="do not write docs/BENCHMARKS.md")
    ap.add_argument(
        "--work",
        type=Path,
        default=None,
        help="the stack's logs and job store (default: a new temporary folder, kept)",
    )
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.faults.split(",") if n.strip()]
    unknown = [n for n in names if n not in FAULTS]
    if unknown:
        ap.error(f"unknown fault(s) {unknown}; choose from {list(FAULTS)}")
    command = (
        "python -m bench.fault_bench"
        + (f" --reps {args.reps}" if args.reps != 10 else "")
        + (f" --faults {','.join(names)}" if names != list(FAULTS) else "")
    )
    records: list[Record] = []
    t0 = time.time()

    def save() -> None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(
            json.dumps(
                {"options": OPTIONS, "reps": args.reps, "records": [asdict(r) for r in records]},
                indent=1,
            )
        )

    def interrupted(signum: int, _frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, interrupted)  # stop the stack on the way out
    work = args.work or Path(tempfile.mkdtemp(prefix="fault-bench-"))
    print(f"stack logs and job store: {work}", flush=True)
    try:
        with rig_up(work) as rig:
            audit = StoreAudit(rig.client)
            for rep in range(args.reps):
                for name in names:
                    t = time.time()
                    try:
                        rec = run_fault(rig, audit, name, rep)
                    except Exception as exc:  # recorded, and the run goes on
                        rec = Record(name, rep, "", error=f"{type(exc).__name__}: {exc}")
                        rig.wait_ready()
                    records.append(rec)
                    save()
                    print(
                        f"rep {rep} {name}: {rec.state or '-'} in {rec.terminal_s} s, "
                        f"halted {rec.halted} (last motion {rec.halt_s} s, owner token "
                        f"dropped {rec.owner_drop_s} s), ready "
                        f"{rec.ready_s} s, next {rec.next_state or '-'}, store "
                        f"{rec.store_ok} {rec.store_note or rec.error or rec.halt_note} "
                        f"[{time.time() - t:.0f} s]",
                        flush=True,
                    )
    except KeyboardInterrupt:
        print("interrupted: the table covers the injections done", flush=True)
    reps = max((r.rep + 1 for r in records), default=0)
    body = section(records, reps, time.time() - t0, command)
    print(body)
    save()
    if not args.no_write and records:
        print(f"\nwritten to {write_section('faults', body)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
