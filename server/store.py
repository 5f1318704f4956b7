"""The job store: SQLite in WAL mode. Jobs, their events and their artifacts (PNG pictures)
are written here before anyone is told about them, so a restarted gateway loses nothing; jobs
that were running when it stopped come back as FAILED("interrupted")."""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

from server.schemas import JobState, ReachEvent, ReachRequest, ReachResult

INTERRUPTED = "interrupted"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    updated REAL NOT NULL,
    state TEXT NOT NULL,
    request TEXT NOT NULL,
    arm_id TEXT NOT NULL,
    idempotency_key TEXT UNIQUE,
    reason TEXT NOT NULL DEFAULT '',
    result TEXT,
    last_seq INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS jobs_created ON jobs (created);
CREATE TABLE IF NOT EXISTS events (
    job_id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    time REAL NOT NULL,
    type TEXT NOT NULL,
    data TEXT NOT NULL,
    PRIMARY KEY (job_id, seq)
);
CREATE TABLE IF NOT EXISTS artifacts (
    job_id TEXT NOT NULL,
    name TEXT NOT NULL,
    mime TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (job_id, name)
);
"""


class StoredJob:
    """A job row as stored (the API adds its URLs)."""

    __slots__ = ("created", "id", "last_seq", "reason", "request", "result", "state", "updated")

    def __init__(self, row: sqlite3.Row) -> None:
        self.id: str = row["id"]
        self.created: float = row["created"]
        self.updated: float = row["updated"]
        self.state = JobState(row["state"])
        self.request = ReachRequest.model_validate_json(row["request"])
        self.reason: str = row["reason"]
        self.result = (
            None if row["result"] is None else ReachResult.model_validate_json(row["result"])
        )
        self.last_seq: int = row["last_seq"]


class JobStore:
    """Thread-safe access to one SQLite file (`:memory:` for a throwaway store)."""

    def __init__(self, path: str | Path) -> None:
        if str(path) != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.Lock()
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(_SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # ---------------------------------------------------------------------------------- jobs

    def create(self, job_id: str, request: ReachRequest) -> StoredJob:
        now = time.time()
        with self._lock:
            self._db.execute(
                "INSERT INTO jobs (id, created, updated, state, request, arm_id, idempotency_key)"
                " VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    job_id,
                    now,
                    now,
                    JobState.QUEUED.value,
                    request.model_dump_json(),
                    request.arm_id,
                    request.options.idempotency_key,
                ),
            )
        job = self.get(job_id)
        assert job is not None
        return job

    def get(self, job_id: str) -> StoredJob | None:
        with self._lock:
            row = self._db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else StoredJob(row)

    def by_idempotency_key(self, key: str) -> StoredJob | None:
        with self._lock:
            row = self._db.execute(
                "SELECT * FROM jobs WHERE idempotency_key = ?", (key,)
            ).fetchone()
        return None if row is None else StoredJob(row)

    def page(
        self, offset: int, limit: int, state: JobState | None = None
    ) -> tuple[list[StoredJob], int]:
        """Newest first."""
        where, args = ("WHERE state = ?", [state.value]) if state else ("", [])
        with self._lock:
            total = self._db.execute(f"SELECT COUNT(*) FROM jobs {where}", args).fetchone()[0]
            rows = self._db.execute(
                f"SELECT * FROM jobs {where} ORDER BY created DESC, id LIMIT ? OFFSET ?",
                [*args, limit, offset],
            ).fetchall()
        return [StoredJob(r) for r in rows], int(total)

    def set_state(
        self, job_id: str, state: JobState, reason: str = "", result: ReachResult | None = None
    ) -> None:
        with self._lock:
            self._db.execute(
                "UPDATE jobs SET state = ?, reason = ?, result = COALESCE(?, result), updated = ?"
                " WHERE id = ?",
                (
                    state.value,
                    reason,
                    None if result is None else result.model_dump_json(),
                    time.time(),
                    job_id,
                ),
            )

    def unfinished(self) -> list[StoredJob]:
        terminal = [s.value for s in JobState if s.terminal]
        with self._lock:
            rows = self._db.execute(
                "SELECT * FROM jobs WHERE state NOT IN (?, ?, ?) ORDER BY created", terminal
            ).fetchall()
        return [StoredJob(r) for r in rows]

    # -------------------------------------------------------------------------------- events

    def append_event(self, job_id: str, type_: str, data: dict[str, Any]) -> ReachEvent:
        """Write the job's next event (seq = last + 1) in one transaction and return it."""
        now = time.time()
        text = json.dumps(data, separators=(",", ":"), allow_nan=False)
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                row = self._db.execute(
                    "SELECT last_seq FROM jobs WHERE id = ?", (job_id,)
                ).fetchone()
                if row is None:
                    raise KeyError(job_id)
                seq = int(row[0]) + 1
                self._db.execute(
                    "INSERT INTO events (job_id, seq, time, type, data) VALUES (?, ?, ?, ?, ?)",
                    (job_id, seq, now, type_, text),
                )
                self._db.execute(
                    "UPDATE jobs SET last_seq = ?, updated = ? WHERE id = ?", (seq, now, job_id)
                )
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        return ReachEvent(job_id=job_id, seq=seq, time=now, type=type_, data=data)

    def events(self, job_id: str, after: int = 0, limit: int = 10_000) -> list[ReachEvent]:
        with self._lock:
            rows = self._db.execute(
                "SELECT * FROM events WHERE job_id = ? AND seq > ? ORDER BY seq LIMIT ?",
                (job_id, after, limit),
            ).fetchall()
        return [
            ReachEvent(
                job_id=r["job_id"],
                seq=r["seq"],
                time=r["time"],
                type=r["type"],
                data=json.loads(r["data"]),
            )
            for r in rows
        ]

    # ----------------------------------------------------------------------------- artifacts

    def put_artifact(self, job_id: str, name: str, mime: str, data: bytes) -> None:
        with self._lock:
            self._db.execute(
                "INSERT OR REPLACE INTO artifacts (job_id, name, mime, data) VALUES (?, ?, ?, ?)",
                (job_id, name, mime, data),
            )

    def artifact(self, job_id: str, name: str) -> tuple[str, bytes] | None:
        with self._lock:
            row = self._db.execute(
                "SELECT mime, data FROM artifacts WHERE job_id = ? AND name = ?", (job_id, name)
            ).fetchone()
        return None if row is None else (row["mime"], bytes(row["data"]))

    def artifact_names(self, job_id: str) -> list[str]:
        with self._lock:
            rows = self._db.execute(
                "SELECT name FROM artifacts WHERE job_id = ? ORDER BY name", (job_id,)
            ).fetchall()
        return [r[0] for r in rows]
