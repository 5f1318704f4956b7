"""Owner leases: whoever starts motion on an arm for a job (the gateway) declares a liveliness
token `hyreach/owners/<gateway_id>/<job_id>` and passes that key, the owner, with every call
that moves the arm (`execute` to a control worker, `reset` and `actuate` to an arm node, which
also takes it as its holder with `acquire`). The callee follows the token with an `OwnerWatch`
and halts the moment it drops (the owner crashed, was killed or closed its session), so no
motion goes on unsupervised. The contract is in docs/ZENOH.md."""

from __future__ import annotations

import logging
import re
import threading
import time
from collections.abc import Callable

import zenoh

from hyreach.errors import BackendError
from hyreach.wire import WireError

log = logging.getLogger(__name__)
OWNERS = "hyreach/owners"
OWNER_PATTERN = r"^hyreach/owners/[A-Za-z0-9_\-]{1,64}/[A-Za-z0-9_\-]{1,64}$"
_OWNER = re.compile(OWNER_PATTERN)
LIVE_CHECK_S = 1.0  # s: longest wait to see an owner's token up


def owner_key(gateway_id: str, job_id: str) -> str:
    """The owner token of job `job_id` run by gateway `gateway_id`."""
    key = f"{OWNERS}/{gateway_id}/{job_id}"
    if not _OWNER.match(key):
        raise ValueError(f"{key!r} is not a valid owner key ({OWNER_PATTERN})")
    return key


def job_of(owner: str) -> str:
    """The job id in owner key `owner` (its last segment)."""
    return owner.rsplit("/", 1)[-1]


def check_owner(value: object) -> str | None:
    """A message's `owner` field: None, or an owner key (anything else is a `WireError`)."""
    if value is None:
        return None
    if not isinstance(value, str) or not _OWNER.match(value):
        raise WireError(f"owner must be an owner key like {OWNERS}/<gateway>/<job>, got {value!r}")
    return value


def owner_live(session: zenoh.Session, key: str, within_s: float = LIVE_CHECK_S) -> bool:
    """Whether a liveliness query on `session` sees token `key` up within `within_s` s
    (asked again every 20 ms: a token just declared may be en route)."""
    deadline = time.monotonic() + within_s
    while True:
        replies = session.liveliness().get(key, timeout=within_s)
        if any(r.ok is not None for r in replies):
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)


class OwnerWatch:
    """Follows the liveliness token `key`; calls `on_lost()` once, on a thread of its own (so it
    may call zenoh), when the token drops. Raises `BackendError` when the token is not up."""

    def __init__(
        self, session: zenoh.Session, key: str, on_lost: Callable[[], None], what: str = ""
    ) -> None:
        self.key, self._on_lost, self._what = key, on_lost, what
        self._fired = threading.Event()
        self._lock = threading.Lock()
        self._closed = self._ready = False
        # subscribe first, then ask: a token that drops in between is still seen dropping
        self._sub = session.liveliness().declare_subscriber(key, self._on_sample)
        alive = owner_live(session, key)
        with self._lock:
            self._ready = alive and not self._fired.is_set()
        if not self._ready:
            self.close()
            raise BackendError(f"owner {key} is not live; {what or 'motion'} refused")

    @property
    def lost(self) -> bool:
        """Whether the owner's token has dropped."""
        return self._fired.is_set()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.DELETE:
            return
        with self._lock:
            if self._fired.is_set():
                return
            self._fired.set()
            run = self._ready and not self._closed
        if run:
            log.warning("owner %s went away: halting %s", self.key, self._what or "its motion")
            threading.Thread(target=self._on_lost, name="owner-lost", daemon=True).start()

    def close(self) -> None:
        """Stop following the token (idempotent); `on_lost` is not called after this."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._sub.undeclare()
