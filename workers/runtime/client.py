"""Calling workers: find the live ones of a kind through liveliness, call a verb with a
timeout, and fail over to another live worker when one does not answer. A call carries the
caller's log context (job id, stage) as its query attachment (`workers.runtime.logs`)."""

from __future__ import annotations

import itertools
import threading

import zenoh

from hyreach.errors import HyReachError
from hyreach.wire import WireError, unpack
from workers.runtime import logs
from workers.runtime.node import token_key, verb_key


class WorkerUnavailableError(HyReachError):
    """No live worker of the kind answered in time."""


class RemoteError(HyReachError):
    """The worker answered with an error: `code` says which kind."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code


class WorkerClient:
    """Calls verbs on workers of one kind."""

    def __init__(self, session: zenoh.Session, kind: str) -> None:
        self.session, self.kind = session, kind
        self._rr = itertools.count()
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        # liveliness events keep the set current (history: the tokens already up, then changes)
        self._sub = session.liveliness().declare_subscriber(
            token_key(kind, "*"), self._on_token, history=True
        )

    def _on_token(self, sample: zenoh.Sample) -> None:
        wid = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._alive.discard(wid)
            else:
                self._alive.add(wid)

    def live(self, timeout: float = 1.0) -> list[str]:
        """Ids of the workers of this kind whose liveliness token is up, sorted (from the
        liveliness subscription; a direct query when it has seen nobody yet)."""
        with self._lock:
            ids = set(self._alive)
        if not ids:
            for r in self.session.liveliness().get(token_key(self.kind, "*"), timeout=timeout):
                if r.ok is not None:
                    ids.add(str(r.ok.key_expr).rsplit("/", 1)[-1])
        return sorted(ids)

    def close(self) -> None:
        """Stop following liveliness."""
        self._sub.undeclare()

    def call(
        self, verb: str, payload: bytes, timeout: float = 30.0, worker_id: str | None = None
    ) -> bytes:
        """Send `payload` to `verb` on a live worker (the given one, or round-robin over the
        live ones, trying the next on silence) and return the reply bytes. Raises
        `WorkerUnavailableError` when nobody answers, `RemoteError` for an error reply."""
        ids = [worker_id] if worker_id else self.live()
        if not ids:
            raise WorkerUnavailableError(
                f"no live {self.kind} worker (liveliness hyreach/workers/{self.kind}/*)"
            )
        start = next(self._rr) % len(ids)
        tried, carried = [], logs.attachment()
        for wid in ids[start:] + ids[:start]:
            tried.append(wid)
            for reply in self.session.get(
                verb_key(self.kind, wid, verb), payload=payload, timeout=timeout, attachment=carried
            ):
                if reply.ok is None:
                    continue
                data = reply.ok.payload.to_bytes()
                try:
                    kind, body, _ = unpack(data)
                except WireError:
                    return data
                if kind == "error":
                    raise RemoteError(str(body.get("code")), str(body.get("message")))
                return data
        raise WorkerUnavailableError(
            f"{self.kind} workers {', '.join(tried)} did not answer {verb!r} within {timeout:.0f} s"
        )
