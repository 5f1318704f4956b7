"""A worker node: announces `hyreach/workers/<kind>/<id>` by liveliness and serves each verb
on `hyreach/<kind>/<id>/<verb>`. Handlers take and return message bytes (see hyreach.wire);
parsing stays in the handlers, the loop here only routes. A handler's exception becomes an
error reply `{"code", "message"}`, never a crash of the node."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Collection, Mapping

import zenoh

from hyreach.errors import HyReachError
from hyreach.wire import WireError, pack
from workers.runtime import logs

log = logging.getLogger(__name__)
Handler = Callable[[bytes], bytes]


def token_key(kind: str, worker_id: str) -> str:
    return f"hyreach/workers/{kind}/{worker_id}"


def verb_key(kind: str, worker_id: str, verb: str) -> str:
    return f"hyreach/{kind}/{worker_id}/{verb}"


def error_reply(code: str, message: str) -> bytes:
    return pack("error", {"code": code, "message": message})


class WorkerNode:
    """Serve `handlers` (verb -> handler) as worker `worker_id` of `kind` on `session`; the
    `quiet` verbs are logged at DEBUG only."""

    def __init__(
        self,
        session: zenoh.Session,
        kind: str,
        worker_id: str,
        handlers: Mapping[str, Handler],
        quiet: Collection[str] = (),
    ) -> None:
        for part in (kind, worker_id, *handlers):
            if not part or any(c in part for c in "/*$#?"):
                raise ValueError(f"{part!r} is not a valid key segment")
        self.session, self.kind, self.worker_id = session, kind, worker_id
        self._handlers = dict(handlers)
        self._quiet = frozenset(quiet)
        self._queryables = [
            session.declare_queryable(verb_key(kind, worker_id, v), self._serve(v), complete=True)
            for v in self._handlers
        ]
        self._token = session.liveliness().declare_token(token_key(kind, worker_id))
        self._stopped = threading.Event()
        logs.event(log, "worker.up", worker=f"{kind}/{worker_id}", verbs=sorted(self._handlers))

    def _serve(self, verb: str) -> Callable[[zenoh.Query], None]:
        handler = self._handlers[verb]
        level = logging.DEBUG if verb in self._quiet else logging.INFO
        who = f"{self.kind}/{self.worker_id}"

        def on_query(query: zenoh.Query) -> None:
            data = query.payload.to_bytes() if query.payload is not None else b""
            carried = query.attachment.to_bytes() if query.attachment is not None else None
            with logs.bound(**logs.from_attachment(carried)):
                logs.event(log, "verb.request", level, worker=who, verb=verb, nbytes=len(data))
                t0 = time.monotonic()
                failed: dict[str, str] = {}
                lvl, bug = level, None
                try:
                    out = handler(data)
                except (WireError, ValueError) as exc:
                    failed, lvl = {"error": "bad_request", "why": str(exc)}, logging.WARNING
                except HyReachError as exc:
                    failed, lvl = {"error": type(exc).__name__, "why": str(exc)}, logging.WARNING
                except Exception as exc:  # a bug: report it, keep serving
                    failed = {"error": "internal", "why": f"{type(exc).__name__}: {exc}"}
                    lvl, bug = logging.ERROR, exc
                if failed:
                    out = error_reply(failed["error"], failed["why"])
                logs.event(
                    log,
                    "verb.reply",
                    lvl,
                    bug,
                    worker=who,
                    verb=verb,
                    ok=not failed,
                    duration_s=round(time.monotonic() - t0, 4),
                    **failed,
                )
                query.reply(query.key_expr, out)

        return on_query

    def close(self) -> None:
        """Withdraw the liveliness token and the queryables."""
        if self._stopped.is_set():
            return
        self._stopped.set()
        logs.event(log, "worker.down", worker=f"{self.kind}/{self.worker_id}")
        self._token.undeclare()
        for q in self._queryables:
            q.undeclare()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until `close()` (or the timeout); True when closed."""
        return self._stopped.wait(timeout)
