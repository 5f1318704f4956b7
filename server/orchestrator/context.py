"""What every stage of one reach shares: the job, its event stream, the workers, the arm."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hyreach.errors import HyReachError
from server.events import EventBus
from server.fleet import Fleet
from server.schemas import JobState, ReachRequest
from server.settings import StageTimeouts
from server.store import JobStore
from workers.arm.proxy import ZenohArm
from workers.runtime import logs

log = logging.getLogger(__name__)
PERCEPTION, PLANNING, CONTROL, ARM = "perception", "planning", "control", "arm"


class ReachFailedError(HyReachError):
    """A reach ends FAILED with this reason (a sentence a person can act on)."""


class NoPlanError(ReachFailedError):
    """Every planning attempt failed; `look_at` (world m), when the planner gave one, is where
    unknown space blocked the goal configurations most."""

    def __init__(self, message: str, look_at: tuple[float, float, float] | None = None) -> None:
        super().__init__(message)
        self.look_at = look_at


@dataclass
class JobContext:
    job_id: str
    request: ReachRequest
    bus: EventBus
    store: JobStore
    fleet: Fleet
    timeouts: StageTimeouts
    state: JobState = JobState.QUEUED
    timings: dict[str, float] = field(default_factory=dict)
    scored: dict[str, Any] = field(default_factory=dict)  # evaluation-only ReachResult fields
    owner: str | None = None  # the job's owner lease (workers.runtime.lease) once it holds the arm

    def emit(self, type_: str, **data: Any) -> None:
        self.bus.publish(self.job_id, type_, _jsonable(data))

    def enter(self, state: JobState, **data: Any) -> None:
        """Move to `state` (stored, then announced; the stage of the log lines that follow)."""
        logs.bind(stage=state.value)
        logs.event(log, "job.stage", **_jsonable(data))
        self.state = state
        self.store.set_state(self.job_id, state)
        self.emit("state", state=state.value, **data)

    def on_failover(self, kind: str, wid: str, why: str) -> None:
        """Called from the event loop by `Fleet.call` when it gives a worker up."""
        self.emit("worker_failover", kind=kind, worker=wid, why=why)

    @contextmanager
    def timed(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timings[name] = round(self.timings.get(name, 0.0) + time.perf_counter() - t0, 4)

    async def call(self, kind: str, verb: str, payload: bytes, timeout: float) -> bytes:
        """One pure request to any live worker of `kind`, with failover."""
        _, data = await self.fleet.call(kind, verb, payload, timeout, on_failover=self.on_failover)
        return data


class ArmLink:
    """The job's arm: `ZenohArm` calls run off the loop and give up when the node goes away;
    its motion goes under the job's owner lease."""

    def __init__(self, ctx: JobContext) -> None:
        self.ctx = ctx
        self.arm_id = ctx.request.arm_id
        self.proxy = ZenohArm(ctx.fleet.session, self.arm_id, owner=ctx.owner)

    async def run(self, method: str, *args: object) -> Any:
        fn = getattr(self.proxy, method)
        return await self.ctx.fleet.run_watched(ARM, self.arm_id, fn, *args)

    def close(self) -> None:
        self.proxy.close()


def _jsonable(v: Any) -> Any:
    """Event data as plain JSON values (numpy arrays and scalars become lists and floats)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        f = float(v)
        return round(f, 6) if np.isfinite(f) else None
    return v
