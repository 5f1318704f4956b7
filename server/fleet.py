"""The workers the gateway can reach: live ids by kind from zenoh liveliness, and calls to
them that run off the event loop, race the callee's liveliness (a worker whose token drops is
given up at once, not after its timeout) and fail over to another live worker of the kind.
Every call is logged (`worker.call`, then `worker.call.done`, `.failed` or `.failover`, with
its duration) and carries the caller's log context to the worker (`workers.runtime.logs`)."""

from __future__ import annotations

import asyncio
import contextvars
import functools
import itertools
import logging
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import zenoh

from hyreach.wire import WireError, unpack
from workers.runtime import logs
from workers.runtime.client import RemoteError, WorkerUnavailableError
from workers.runtime.node import verb_key

log = logging.getLogger(__name__)
T = TypeVar("T")
TOKENS = "hyreach/workers/**"
NEEDED = ("perception", "planning", "control", "arm")  # the worker kinds every reach calls
FailoverFn = Callable[[str, str, str], None]  # (kind, lost worker id, why)


class WorkerLostError(WorkerUnavailableError):
    """The worker's liveliness token dropped while it was serving our call."""


class Fleet:
    """Live workers on one zenoh session; `call` and `run_watched` are awaited on the loop."""

    def __init__(self, session: zenoh.Session, threads: int = 32) -> None:
        self.session = session
        self.pool = ThreadPoolExecutor(threads, thread_name_prefix="zenoh-call")
        self._lock = threading.Lock()
        self._alive: defaultdict[str, set[str]] = defaultdict(set)
        self._watchers: defaultdict[tuple[str, str], set[Callable[[], None]]] = defaultdict(set)
        self._rr = itertools.count()
        self._sub = session.liveliness().declare_subscriber(TOKENS, self._on_token, history=True)

    def _on_token(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        if len(parts) != 4:
            return
        kind, wid = parts[2], parts[3]
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._alive[kind].discard(wid)
                watchers = list(self._watchers.get((kind, wid), ()))
            else:
                self._alive[kind].add(wid)
                watchers = []
        gone = sample.kind == zenoh.SampleKind.DELETE
        logs.event(log, "worker.left" if gone else "worker.joined", worker=f"{kind}/{wid}")
        for w in watchers:
            w()

    def live(self, kind: str | None = None) -> dict[str, list[str]]:
        """Live worker ids by kind (all kinds, or the one asked for)."""
        with self._lock:
            kinds = [kind] if kind else sorted(k for k, v in self._alive.items() if v)
            return {k: sorted(self._alive.get(k, ())) for k in kinds}

    def is_live(self, kind: str, wid: str) -> bool:
        with self._lock:
            return wid in self._alive.get(kind, ())

    def missing(self, kinds: tuple[str, ...] = NEEDED) -> list[str]:
        """The kinds of `kinds` (every kind a reach needs) with no live worker."""
        with self._lock:
            return [k for k in kinds if not self._alive.get(k)]

    def close(self) -> None:
        self._sub.undeclare()
        self.pool.shutdown(wait=False, cancel_futures=True)

    async def run_watched(self, kind: str, wid: str, fn: Callable[..., T], *args: object) -> T:
        """Run the blocking `fn(*args)` in the pool (in the caller's context, so its log
        context goes along); raise `WorkerLostError` as soon as worker `wid` of `kind` loses
        its liveliness token (the thread is left to time out)."""
        loop = asyncio.get_running_loop()
        lost = asyncio.Event()

        def on_lost() -> None:
            loop.call_soon_threadsafe(lost.set)

        with self._lock:
            self._watchers[(kind, wid)].add(on_lost)
            gone = wid not in self._alive.get(kind, ())
        try:
            if gone:
                raise WorkerLostError(f"{kind} worker {wid} is not live")
            run = functools.partial(contextvars.copy_context().run, fn, *args)
            work = loop.run_in_executor(self.pool, run)
            waiter: asyncio.Future[Any] = asyncio.ensure_future(lost.wait())
            futures: set[asyncio.Future[Any]] = {work, waiter}
            try:
                done, _ = await asyncio.wait(futures, return_when=asyncio.FIRST_COMPLETED)
            finally:
                waiter.cancel()
            if work in done:
                return work.result()
            work.cancel()
            raise WorkerLostError(f"{kind} worker {wid} went away (liveliness token dropped)")
        finally:
            with self._lock:
                self._watchers[(kind, wid)].discard(on_lost)
                if not self._watchers[(kind, wid)]:
                    del self._watchers[(kind, wid)]

    def _get(self, key: str, payload: bytes, timeout: float) -> bytes | None:
        carried = logs.attachment()
        for reply in self.session.get(key, payload=payload, timeout=timeout, attachment=carried):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
        return None

    async def call(
        self,
        kind: str,
        verb: str,
        payload: bytes,
        timeout: float,
        worker_id: str | None = None,
        on_failover: FailoverFn | None = None,
    ) -> tuple[str, bytes]:
        """Call `verb` on a live worker of `kind` (round robin; only `worker_id` when given),
        failing over to the next live one when it goes away or stays silent for `timeout` s.
        Returns (worker id, reply bytes); raises `RemoteError` for an error reply and
        `WorkerUnavailableError` when nobody is left."""
        tried: list[str] = []
        while True:
            ids = [worker_id] if worker_id else self.live(kind)[kind]
            ids = [i for i in ids if i not in tried]
            if not ids:
                what = (
                    f"{kind} workers {', '.join(tried)} failed"
                    if tried
                    else f"no live {kind} worker"
                )
                logs.event(
                    log, "worker.call.unavailable", logging.WARNING, kind=kind, verb=verb, why=what
                )
                raise WorkerUnavailableError(f"{what} ({verb}); none left of that kind")
            wid = ids[next(self._rr) % len(ids)]
            tried.append(wid)
            who = f"{kind}/{wid}"
            logs.event(log, "worker.call", worker=who, verb=verb, timeout_s=timeout)
            t0 = time.monotonic()
            try:
                data = await self.run_watched(
                    kind, wid, self._get, verb_key(kind, wid, verb), payload, timeout
                )
                spent = time.monotonic() - t0
                why = (
                    f"no answer to {verb!r} within {timeout:.0f} s"
                    if spent >= 0.9 * timeout
                    # the query ended early with no reply: nothing serves the verb any more
                    else f"{kind} worker {wid} did not serve {verb!r}: the call ended without "
                    f"a reply after {spent:.2f} s (the worker is gone or not serving it)"
                )
            except WorkerLostError as exc:
                data, why = None, str(exc)
            spent = round(time.monotonic() - t0, 4)
            if data is not None:
                try:
                    got, body, _ = unpack(data)
                except WireError:
                    got, body = "", {}
                if got == "error":
                    code, message = str(body.get("code")), str(body.get("message"))
                    logs.event(
                        log,
                        "worker.call.failed",
                        logging.WARNING,
                        worker=who,
                        verb=verb,
                        duration_s=spent,
                        error=code,
                        why=message,
                    )
                    raise RemoteError(code, message)
                logs.event(log, "worker.call.done", worker=who, verb=verb, duration_s=spent)
                return wid, data
            logs.event(
                log,
                "worker.call.failover",
                logging.WARNING,
                worker=who,
                verb=verb,
                duration_s=spent,
                why=why,
            )
            if on_failover is not None:
                on_failover(kind, wid, why)
