"""Events: written to the store first, then handed to the live subscribers of their job.

Everything here runs on the gateway's event loop; threads hand events over with
`publish_threadsafe`."""

from __future__ import annotations

import asyncio
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from server.schemas import ReachEvent
from server.store import JobStore


class EventBus:
    """Per-job fan-out of persisted events to asyncio queues (one per WebSocket)."""

    def __init__(self, store: JobStore, on_publish: Callable[[ReachEvent], None] | None = None):
        self.store = store
        self._on_publish = on_publish
        self._subs: defaultdict[str, set[asyncio.Queue[ReachEvent]]] = defaultdict(set)

    def publish(self, job_id: str, type_: str, data: dict[str, Any] | None = None) -> ReachEvent:
        """Persist the job's next event, then deliver it to its subscribers."""
        event = self.store.append_event(job_id, type_, data or {})
        for q in self._subs.get(job_id, ()):
            q.put_nowait(event)
        if self._on_publish is not None:
            self._on_publish(event)
        return event

    @contextmanager
    def subscribe(self, job_id: str) -> Iterator[asyncio.Queue[ReachEvent]]:
        """A queue of the job's events published from now on (unbounded: events are small and
        a job has a bounded number of them)."""
        q: asyncio.Queue[ReachEvent] = asyncio.Queue()
        self._subs[job_id].add(q)
        try:
            yield q
        finally:
            self._subs[job_id].discard(q)
            if not self._subs[job_id]:
                del self._subs[job_id]

    def subscribers(self, job_id: str) -> int:
        return len(self._subs.get(job_id, ()))
