"""Structured logs: one JSON object per line per event, in every HyReach process.

Each line holds `ts` (ISO 8601, UTC), `level`, `role` (gateway, hub, serve or the worker kind),
`pid`, `logger`, `msg` (an event name such as `job.accepted`, or a sentence), the correlation
fields `job_id`, `stage`, `worker` (`kind/id`) and `arm` when known, any `extra=` fields and,
for an exception, `exc` (the traceback as text).

The correlation fields come from a context variable: `bind`/`bound` set them for the code
that follows (an asyncio task, a zenoh query handler), so no call passes them on. Across
processes `job_id` and `stage` travel as a zenoh query attachment (`attachment()` on the
caller, `from_attachment()` in the worker node); nothing in a message body changes.

`configure_logging` is called once by every process entry point. The lines go to
`$HYREACH_LOG_DIR/<role>[-<id>].jsonl` when that is set (`hyreach serve` sets it to its logs
folder), else to stderr."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import sys
from collections.abc import Iterator, Mapping
from contextvars import ContextVar, Token
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType
from typing import Any

LOG_DIR_ENV = "HYREACH_LOG_DIR"
LOG_LEVEL_ENV = "HYREACH_LOG_LEVEL"
FIELDS = ("job_id", "stage", "worker", "arm")  # the correlation fields, in line order
CARRIED = ("job_id", "stage")  # what a zenoh query carries to the worker
QUIET_LOGGERS = ("httpx", "httpcore")
_SAFE = re.compile(r"^[A-Za-z0-9_.\-/]{1,128}$")
_RESERVED = set(logging.LogRecord("", 0, "", 0, "", (), None).__dict__) | {"message", "asctime"}
_CONTEXT: ContextVar[Mapping[str, str]] = ContextVar(
    "hyreach_log_context", default=MappingProxyType({})
)


# ------------------------------------------------------------------------------------ context


def bind(**fields: str | None) -> Token[Mapping[str, str]]:
    """Add `fields` (None ones are skipped) to the log context of the running code; returns
    the token for `unbind`."""
    add = {k: str(v) for k, v in fields.items() if v is not None}
    return _CONTEXT.set({**_CONTEXT.get(), **add})


def unbind(token: Token[Mapping[str, str]]) -> None:
    """Restore the log context `bind` replaced."""
    _CONTEXT.reset(token)


@contextlib.contextmanager
def bound(**fields: str | None) -> Iterator[None]:
    """`fields` in the log context within the block."""
    token = bind(**fields)
    try:
        yield
    finally:
        unbind(token)


def context() -> dict[str, str]:
    """The current log context."""
    return dict(_CONTEXT.get())


def attachment() -> bytes | None:
    """The zenoh query attachment carrying the context's `job_id` and `stage` (None: none)."""
    ctx = _CONTEXT.get()
    carried = {k: ctx[k] for k in CARRIED if k in ctx}
    return json.dumps(carried).encode() if carried else None


def from_attachment(raw: bytes | None) -> dict[str, str]:
    """The carried fields of a query attachment; anything malformed is ignored ({})."""
    if not raw:
        return {}
    try:
        value = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return {}
    if not isinstance(value, dict):
        return {}
    return {k: v for k in CARRIED if isinstance(v := value.get(k), str) and _SAFE.match(v)}


# ------------------------------------------------------------------------------------- events


def event(
    logger: logging.Logger,
    name: str,
    /,
    level: int = logging.INFO,
    exc_info: bool | BaseException | None = None,
    **fields: Any,
) -> None:
    """Log the event `name` (the line's `msg`) with `fields` as JSON fields (a field named
    like a `LogRecord` attribute gets a trailing underscore); `exc_info` as in `logging`."""
    extra = {(f"{k}_" if k in _RESERVED else k): v for k, v in fields.items()}
    logger.log(level, name, exc_info=exc_info, extra=extra, stacklevel=2)


class _Context(logging.Filter):
    """Copies the log context onto the record where it is made (the caller's thread)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if not hasattr(record, "_context"):
            record._context = context()
        return True


def _fields(record: logging.LogRecord) -> dict[str, Any]:
    """The record's `extra=` fields."""
    return {
        k: v for k, v in record.__dict__.items() if k not in _RESERVED and not k.startswith("_")
    }


def _plain(v: Any) -> Any:
    """JSON for what `json` does not know: numpy values, paths, enums, the rest as text."""
    if hasattr(v, "tolist"):
        return v.tolist()
    if hasattr(v, "value") and isinstance(v.value, str | int):
        return v.value
    return str(v)


class JsonFormatter(logging.Formatter):
    """One JSON object per record; `static` fields (role, worker) are on every line."""

    def __init__(self, static: Mapping[str, str] | None = None) -> None:
        super().__init__()
        self.static = dict(static or {})

    def format(self, record: logging.LogRecord) -> str:
        ts = datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds")
        line: dict[str, Any] = {
            "ts": ts.replace("+00:00", "Z"),
            "level": record.levelname,
            "role": self.static.get("role"),
            "pid": record.process,
            "logger": record.name,
            "msg": record.getMessage(),
        }
        ctx = getattr(record, "_context", None)
        merged = {
            **{k: v for k, v in self.static.items() if k != "role"},
            **(context() if ctx is None else ctx),
            **_fields(record),
        }
        line.update({k: merged.pop(k) for k in FIELDS if k in merged})
        line.update({(f"{k}_" if k in line else k): v for k, v in merged.items()})
        if record.exc_info:
            line["exc"] = self.formatException(record.exc_info)
        elif record.exc_text:
            line["exc"] = record.exc_text
        return json.dumps(line, default=_plain)


class TextFormatter(logging.Formatter):
    """`LEVEL logger: msg key=value ...` for a person reading stderr."""

    def format(self, record: logging.LogRecord) -> str:
        fields = {**(getattr(record, "_context", None) or {}), **_fields(record)}
        text = f"{record.levelname} {record.name}: {record.getMessage()}"
        text += "".join(f" {k}={v}" for k, v in fields.items())
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


# ---------------------------------------------------------------------------------- configure


def log_path(log_dir: Path, role: str, worker_id: str | None = None) -> Path:
    """The JSON-lines file of a process: `<dir>/<role>[-<id>].jsonl`."""
    return log_dir / (f"{role}-{worker_id}.jsonl" if worker_id else f"{role}.jsonl")


def configure_logging(
    role: str,
    worker_id: str | None = None,
    log_file: Path | None = None,
    level: int | str | None = None,
    console: bool = True,
) -> list[logging.Handler]:
    """Send this process's logs, as JSON lines, to `log_file` (default:
    `log_path($HYREACH_LOG_DIR, role, worker_id)` when that is set), else to stderr; with a
    file and `console`, warnings also go to stderr as text. `level`: default
    `$HYREACH_LOG_LEVEL`, else INFO. Calling it again replaces what it installed (and only
    that); returns the handlers."""
    root = logging.getLogger()
    for h in [h for h in root.handlers if getattr(h, "_hyreach", False)]:
        root.removeHandler(h)
        h.close()
    if log_file is None and os.environ.get(LOG_DIR_ENV):
        log_file = log_path(Path(os.environ[LOG_DIR_ENV]), role, worker_id)
    static = {"role": role} | ({"worker": f"{role}/{worker_id}"} if worker_id else {})
    handlers: list[logging.Handler] = []
    if log_file is not None:
        log_file.parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_file, encoding="utf-8"))
        if console:
            text = logging.StreamHandler(sys.stderr)
            text.setLevel(logging.WARNING)
            text.setFormatter(TextFormatter())
            handlers.append(text)
    else:
        handlers.append(logging.StreamHandler(sys.stderr))
    for h in handlers:
        if h.formatter is None:
            h.setFormatter(JsonFormatter(static))
        h.addFilter(_Context())
        h._hyreach = True  # type: ignore[attr-defined]
        root.addHandler(h)
    root.setLevel(level or os.environ.get(LOG_LEVEL_ENV, "").upper() or logging.INFO)
    for chatty in QUIET_LOGGERS:  # a line per HTTP request of a client library
        logging.getLogger(chatty).setLevel(logging.WARNING)
    return handlers
