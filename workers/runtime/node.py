"""A worker node: announces `hyreach/workers/<kind>/<id>` by liveliness and serves each verb
on `hyreach/<kind>/<id>/<verb>`. Handlers take and return message bytes (see hyreach.wire);
parsing stays in the handlers, the loop here only routes. A handler's exception becomes an
error reply `{"code", "message"}`, never a crash of the node."""

from __future__ import annotations

import logging
import threading
import traceback
from collections.abc import Callable, Mapping

import zenoh

from hyreach.errors import HyReachError
from hyreach.wire import WireError, pack

log = logging.getLogger(__name__)
Handler = Callable[[bytes], bytes]


def token_key(kind: str, worker_id: str) -> str:
    return f"hyreach/workers/{kind}/{worker_id}"


def verb_key(kind: str, worker_id: str, verb: str) -> str:
    return f"hyreach/{kind}/{worker_id}/{verb}"


def error_reply(code: str, message: str) -> bytes:
    return pack("error", {"code": code, "message": message})


class WorkerNode:
    """Serve `handlers` (verb -> handler) as worker `worker_id` of `kind` on `session`."""

    def __init__(
        self, session: zenoh.Session, kind: str, worker_id: str, handlers: Mapping[str, Handler]
    ) -> None:
        for part in (kind, worker_id, *handlers):
            if not part or any(c in part for c in "/*$#?"):
                raise ValueError(f"{part!r} is not a valid key segment")
        self.session, self.kind, self.worker_id = session, kind, worker_id
        self._handlers = dict(handlers)
        self._queryables = [
            session.declare_queryable(verb_key(kind, worker_id, v), self._serve(v), complete=True)
            for v in self._handlers
        ]
        self._token = session.liveliness().declare_token(token_key(kind, worker_id))
        self._stopped = threading.Event()

    def _serve(self, verb: str) -> Callable[[zenoh.Query], None]:
        handler = self._handlers[verb]

        def on_query(query: zenoh.Query) -> None:
            data = query.payload.to_bytes() if query.payload is not None else b""
            try:
                out = handler(data)
            except (WireError, ValueError) as exc:
                out = error_reply("bad_request", str(exc))
            except HyReachError as exc:
                out = error_reply(type(exc).__name__, str(exc))
            except Exception as exc:  # a bug: report it, keep serving
                log.error("%s/%s: %s\n%s", self.kind, verb, exc, traceback.format_exc())
                out = error_reply("internal", f"{type(exc).__name__}: {exc}")
            query.reply(query.key_expr, out)

        return on_query

    def close(self) -> None:
        """Withdraw the liveliness token and the queryables."""
        if self._stopped.is_set():
            return
        self._stopped.set()
        self._token.undeclare()
        for q in self._queryables:
            q.undeclare()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until `close()` (or the timeout); True when closed."""
        return self._stopped.wait(timeout)
