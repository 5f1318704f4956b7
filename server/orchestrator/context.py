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


Point = tuple[float, float, float]


class NoPlanError(ReachFailedError):
    """Every planning attempt failed; `look_at` (world m), when the planners gave any, are the
    places where unknown space blocked the goal configurations, the one most attempts named
    first (`planning.blocker_spots`)."""

    def __init__(self, message: str, look_at: list[Point] | None = None) -> None:
        super().__init__(message)
        self.look_at: list[Point] = list(look_at or [])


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
    # inside each timed section (`timed`): seconds by part (`spend`), "other" the rest
    profile: dict[str, dict[str, float]] = field(default_factory=dict)
    section: str = "outside"  # the timed section running now
    memo: dict[Any, Any] = field(default_factory=dict)  # what a stage built, for the next one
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
        """Time section `name` (s, summed over its runs, in `timings`); the `spend` calls
        inside it split it in `profile[name]`."""
        t0 = time.perf_counter()
        outer, self.section = self.section, name
        try:
            yield
        finally:
            self.section = outer
            self.timings[name] = round(self.timings.get(name, 0.0) + time.perf_counter() - t0, 4)

    def spend(self, part: str, seconds: float) -> None:
        """Add `seconds` to `part` of the running section's profile."""
        d = self.profile.setdefault(self.section, {})
        d[part] = round(d.get(part, 0.0) + float(seconds), 4)

    def spend_all(self, prefix: str, timings: dict[str, Any], skip: tuple[str, ...] = ()) -> None:
        """A worker's own timings (s) into the running section, each named `prefix.key`; the
        keys in `skip` (counts, or totals of the others) left out."""
        for k, v in timings.items():
            if k in skip:
                continue
            if isinstance(v, int | float) and np.isfinite(v) and v >= 0:
                self.spend(f"{prefix}.{k}", float(v))

    def time_profile(self) -> dict[str, dict[str, float]]:
        """Each timed section's parts and `other` (its time no part accounts for; calls are
        wall time at the gateway, `worker.*` parts what the worker measured inside them)."""
        out: dict[str, dict[str, float]] = {}
        for name, total in self.timings.items():
            parts = dict(self.profile.get(name, {}))
            called = sum(v for k, v in parts.items() if k.startswith(("call.", "arm.")))
            parts["other"] = round(max(0.0, total - called), 4)
            out[name] = parts
        return out

    async def call(self, kind: str, verb: str, payload: bytes, timeout: float) -> bytes:
        """One pure request to any live worker of `kind`, with failover."""
        t0 = time.perf_counter()
        try:
            _, data = await self.fleet.call(
                kind, verb, payload, timeout, on_failover=self.on_failover
            )
        finally:
            self.spend(f"call.{kind}.{verb}", time.perf_counter() - t0)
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
        t0 = time.perf_counter()
        try:
            return await self.ctx.fleet.run_watched(ARM, self.arm_id, fn, *args)
        finally:
            self.ctx.spend(f"arm.{method}", time.perf_counter() - t0)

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
