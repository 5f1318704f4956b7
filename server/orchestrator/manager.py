"""The job manager: accepts reaches (only for a goal whose every word the query reader knows,
and only while a worker of every kind a reach needs is live), runs one at a time per arm
(others wait, a bounded queue), cancels, stops arms, and closes every job with one final event.
A cancelled or timed-out reach hands its arm on only once the arm node has confirmed that its
motion ended. No job outlives the job timeout.

Owner leases (`workers.runtime.lease`): a job on an arm declares the liveliness token
`hyreach/owners/<gateway id>/<job id>` and holds the arm under it (`acquire` on the arm node)
for as long as it runs; its motion calls and control executions carry it, and the arm node and
control worker halt the moment it drops, so a gateway that dies leaves nothing moving. The job
releases the arm once the node says its motion has ended, then withdraws the token.

A gateway start first stops (waiting for the node to confirm) every arm that a job left
running had, then turns those jobs into FAILED("interrupted").

Logs (`workers.runtime.logs`): `job.accepted`/`job.refused` at submit, `job.started` when the
job gets its arm, `job.ended` with the state and reason; a job's task runs with its job id and
arm in the log context, so every line it causes, in any process it calls, carries them."""

from __future__ import annotations

import asyncio
import logging
import time
import uuid
from collections import Counter, defaultdict
from collections.abc import Awaitable
from typing import Any, TypeVar

from hyreach.errors import HyReachError
from hyreach.wire import WireError, pack, unpack
from server.events import EventBus
from server.fleet import Fleet
from server.metrics import Metrics
from server.orchestrator.context import ARM, CONTROL, JobContext, ReachFailedError
from server.orchestrator.reach import run_reach
from server.schemas import JobState, ReachRequest, ReachResult, StopReply
from server.settings import GatewaySettings
from server.store import INTERRUPTED, JobStore, StoredJob
from workers.arm.messages import pack_acquire, pack_release
from workers.perception.detection.query import read_known_query
from workers.runtime import logs
from workers.runtime.client import RemoteError, WorkerUnavailableError
from workers.runtime.lease import owner_key
from workers.runtime.node import verb_key

log = logging.getLogger(__name__)
T = TypeVar("T")
ARM_SETTLE_S = 5.0  # s: longest wait for an arm node to confirm its motion ended
RECOVER_WAIT_S = 5.0  # s: longest wait, at a start, to see an arm a job left running


class QueueFullError(HyReachError):
    """Too many reaches are waiting for this arm."""


class IdempotencyConflictError(HyReachError):
    """The idempotency key was used before with a different request."""


class MissingWorkersError(HyReachError):
    """No live worker of a kind every reach needs."""


class JobManager:
    """Owns the running reach tasks; every method runs on the gateway's event loop."""

    def __init__(
        self,
        store: JobStore,
        bus: EventBus,
        fleet: Fleet,
        settings: GatewaySettings,
        metrics: Metrics | None = None,
    ) -> None:
        self.store, self.bus, self.fleet, self.settings = store, bus, fleet, settings
        self.metrics = metrics or Metrics()
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._contexts: dict[str, JobContext] = {}
        self._why_cancelled: dict[str, str] = {}
        self._arm_locks: defaultdict[str, asyncio.Lock] = defaultdict(asyncio.Lock)
        self._waiting: Counter[str] = Counter()
        self._active: dict[str, str] = {}  # arm id -> running job id
        self.gateway_id = uuid.uuid4().hex[:12]  # names this gateway's owner tokens

    # ------------------------------------------------------------------------------- lifecycle

    async def recover(self) -> int:
        """Close the jobs a previous gateway left unfinished: first stop every arm one of them
        had begun on (control workers stop executing on it, the arm node confirms its motion
        ended), then mark them FAILED("interrupted")."""
        jobs = self.store.unfinished()
        arms = sorted({j.request.arm_id for j in jobs if j.state != JobState.QUEUED})
        await asyncio.gather(*(self._stop_left_running(a) for a in arms))
        for job in jobs:
            self._finish(job.id, JobState.FAILED, INTERRUPTED, None)
        return len(jobs)

    async def _stop_left_running(self, arm_id: str) -> None:
        """Stop arm `arm_id`, which a job of a previous gateway was running on, once this
        gateway sees it (waiting at most `RECOVER_WAIT_S`)."""
        deadline = asyncio.get_running_loop().time() + RECOVER_WAIT_S
        while not self.fleet.is_live(ARM, arm_id):
            if asyncio.get_running_loop().time() >= deadline:
                log.warning("arm %s had a job running but is not live: not stopped", arm_id)
                return
            await asyncio.sleep(0.05)
        _, idle = await self._halt_arm(arm_id, ARM_SETTLE_S)
        log.warning(
            "arm %s had a job running: stopped%s",
            arm_id,
            "" if idle else f", but it did not confirm its motion ended in {ARM_SETTLE_S:.0f} s",
        )

    async def shutdown(self) -> None:
        """Cancel every job (they end FAILED "interrupted") and halt their arms."""
        for job_id, task in list(self._tasks.items()):
            self._why_cancelled[job_id] = INTERRUPTED
            await self._halt_arm(self.store.get(job_id).request.arm_id)  # type: ignore[union-attr]
            task.cancel()  # (a no-op for a job that ended meanwhile)
        if self._tasks:
            await asyncio.wait(list(self._tasks.values()), timeout=10)

    # ---------------------------------------------------------------------------------- submit

    def submit(self, request: ReachRequest) -> tuple[StoredJob, bool]:
        """Store and start a reach; returns (job, created). An idempotency key seen before
        returns that job (created False)."""
        try:
            old = self._admit(request)
        except HyReachError as exc:
            logs.event(log, "job.refused", logging.WARNING, arm=request.arm_id, why=str(exc))
            raise
        if old is not None:
            return old, False
        arm = request.arm_id
        job_id = uuid.uuid4().hex
        job = self.store.create(job_id, request)
        opts = request.options
        logs.event(
            log,
            "job.accepted",
            job_id=job_id,
            arm=arm,
            goal=request.goal,
            scene=request.scene,
            method=opts.method,
            queued=self._waiting[arm],
        )
        self.bus.publish(job_id, "state", {"state": JobState.QUEUED.value})
        self._waiting[arm] += 1
        self.metrics.running.inc()
        self._tasks[job_id] = asyncio.create_task(
            self._run(job_id, request), name=f"reach-{job_id}"
        )
        return job, True

    def _admit(self, request: ReachRequest) -> StoredJob | None:
        """The job of a known idempotency key (None: a new one may start); raises why a new
        reach is refused now. A goal the query reader cannot read, or one with a word it does
        not know (it would detect nothing), raises its `QueryError` before anything else."""
        read_known_query(request.goal)
        key = request.options.idempotency_key
        if key is not None:
            old = self.store.by_idempotency_key(key)
            if old is not None:
                if old.request != request:
                    raise IdempotencyConflictError(
                        f"idempotency key {key!r} was used for a different request (job {old.id})"
                    )
                return old
        missing = self.fleet.missing()
        if missing:
            raise MissingWorkersError(
                f"no live {', '.join(missing)} worker: a reach needs a live perception, "
                "planning, control and arm worker; retry when GET /readyz is 200"
            )
        arm = request.arm_id
        if self._waiting[arm] >= self.settings.max_queued_per_arm:
            raise QueueFullError(
                f"{self._waiting[arm]} reaches are already waiting for arm {arm}; retry later"
            )
        return None

    async def _run(self, job_id: str, request: ReachRequest) -> None:
        arm = request.arm_id
        logs.bind(job_id=job_id, arm=arm)  # this task's own context: every line it logs
        t0 = time.monotonic()
        ctx = JobContext(job_id, request, self.bus, self.store, self.fleet, self.settings.timeouts)
        state, reason, result = JobState.FAILED, "", None
        try:
            try:
                async with self._arm_locks[arm]:
                    self._waiting[arm] -= 1
                    self._active[arm] = job_id
                    logs.event(log, "job.started", waited_s=round(time.monotonic() - t0, 3))
                    self._contexts[job_id] = ctx
                    key = owner_key(self.gateway_id, job_id)
                    token = self.fleet.session.liveliness().declare_token(key)
                    try:
                        try:
                            await self._acquire(ctx, key)
                            result = await asyncio.wait_for(
                                run_reach(ctx), self.settings.timeouts.job
                            )
                        except (asyncio.CancelledError, TimeoutError):
                            # the next reach gets the arm once its node says the motion ended
                            await _to_the_end(self._halt_arm(arm, ARM_SETTLE_S))
                            raise
                    finally:
                        try:
                            await _to_the_end(self._release(ctx, key))
                        finally:
                            token.undeclare()  # anything still moving for this job halts now
                state = JobState.DONE if result.reached else JobState.FAILED
                reason = result.reason
            finally:
                if self._active.get(arm) == job_id:
                    del self._active[arm]
                else:
                    self._waiting[arm] -= 1  # cancelled while waiting for the arm
        except asyncio.CancelledError:
            why = self._why_cancelled.pop(job_id, "cancelled")
            state = JobState.FAILED if why == INTERRUPTED else JobState.CANCELLED
            reason = why
        except TimeoutError:
            reason = f"timed out after {self.settings.timeouts.job:.0f} s"
        except ReachFailedError as exc:
            reason = str(exc)
        except WorkerUnavailableError as exc:
            reason = f"worker unavailable: {exc}"
        except RemoteError as exc:
            reason = f"worker error: {exc}"
        except HyReachError as exc:
            reason = f"{type(exc).__name__}: {exc}"
        except Exception as exc:  # a bug: the job still ends, with the reason
            log.exception("reach %s crashed", job_id)
            reason = f"internal error: {type(exc).__name__}: {exc}"
        finally:
            self._contexts.pop(job_id, None)
            self._tasks.pop(job_id, None)
        if result is None and (ctx.timings or ctx.scored):
            result = ReachResult(
                reached=False,
                reason=reason,
                timings_s=dict(ctx.timings),
                profile_s=ctx.time_profile(),
                **ctx.scored,
            )
        for stage, seconds in ctx.timings.items():
            self.metrics.stage.labels(stage).observe(seconds)
        self.metrics.running.dec()
        self._finish(job_id, state, reason, result, time.monotonic() - t0)

    def _finish(
        self,
        job_id: str,
        state: JobState,
        reason: str,
        result: ReachResult | None,
        seconds: float | None = None,
    ) -> None:
        logs.event(
            log,
            "job.ended",
            logging.INFO if state == JobState.DONE else logging.WARNING,
            job_id=job_id,
            stage=state.value,
            state=state.value,
            reason=reason,
            duration_s=None if seconds is None else round(seconds, 3),
        )
        self.store.set_state(job_id, state, reason, result)
        self.metrics.jobs.labels(state.value).inc()
        self.bus.publish(job_id, "state", {"state": state.value, "reason": reason})
        self.bus.publish(
            job_id,
            "final",
            {
                "state": state.value,
                "reason": reason,
                "result": None if result is None else result.model_dump(mode="json"),
            },
        )

    # ---------------------------------------------------------------------------- owner lease

    async def _acquire(self, ctx: JobContext, key: str) -> None:
        """Hold the job's arm under owner `key` (its token is up); an arm that is not live is
        left to the reach to report."""
        arm = ctx.request.arm_id
        if not self.fleet.is_live(ARM, arm):
            return
        try:
            await self.fleet.call(
                ARM, "acquire", pack_acquire(key), self.settings.timeouts.arm_query, arm
            )
        except RemoteError as exc:
            raise ReachFailedError(f"arm {arm} could not be held: {exc}") from None
        ctx.owner = key

    async def _release(self, ctx: JobContext, key: str) -> None:
        """Give the job's arm back once its node says no motion is in progress (halting it
        when it does not say so within `ARM_SETTLE_S`)."""
        arm = ctx.request.arm_id
        if ctx.owner is None or not self.fleet.is_live(ARM, arm):
            return
        release = pack_release(key, ARM_SETTLE_S)
        reply = await asyncio.to_thread(
            self._ask, verb_key(ARM, arm, "release"), release, 3.0 + ARM_SETTLE_S
        )
        if reply is not None and "code" in reply:  # refused: the arm is not ours any more
            log.warning("arm %s refused job %s's release: %s", arm, ctx.job_id, reply)
        elif reply is None or not reply.get("idle", False):
            log.warning("arm %s still moving as job %s ends: stopping it", arm, ctx.job_id)
            await self._halt_arm(arm, ARM_SETTLE_S)

    # ------------------------------------------------------------------------- cancel and stop

    async def cancel(self, job_id: str, why: str = "cancelled by operator") -> StoredJob | None:
        """Cancel a queued or running job: its arm's motion is halted at the next control
        step (by the job itself, which frees the arm once the arm node confirms the motion
        ended); waits (briefly) until the job has its final state."""
        job = self.store.get(job_id)
        if job is None or job.state.terminal or job_id not in self._tasks:
            return job
        task = self._tasks[job_id]
        self._why_cancelled[job_id] = why
        logs.event(log, "job.cancel", job_id=job_id, why=why)
        task.cancel()
        await asyncio.wait({task}, timeout=5.0 + ARM_SETTLE_S)
        return self.store.get(job_id)

    async def stop_arm(self, arm_id: str) -> StopReply:
        """Halt `arm_id` now: control workers stop executing on it, the arm stops its motion,
        and the reach running on it ends CANCELLED ("arm stopped")."""
        job_id = self._active.get(arm_id)
        logs.event(log, "arm.stop", logging.WARNING, arm=arm_id, job_id=job_id)
        n, arm_ok = await self._halt_arm(arm_id)
        if job_id is not None and job_id in self._tasks:
            self._why_cancelled[job_id] = "arm stopped by operator"
            task = self._tasks[job_id]
            task.cancel()
            await asyncio.wait({task}, timeout=5.0 + ARM_SETTLE_S)
        return StopReply(
            arm_id=arm_id, job_id=job_id, control_workers_stopped=n, arm_stopped=arm_ok
        )

    async def _halt_arm(self, arm_id: str, settle_s: float = 0.0) -> tuple[int, bool]:
        """Every live control worker stops executing on `arm_id`, then the arm stops; with
        `settle_s` the arm node answers once its motion has ended (waiting at most that long).
        Returns (control workers that answered, whether the arm answered, and settling, said
        it is idle)."""
        controls = self.fleet.live(CONTROL)[CONTROL]
        asks = [(verb_key(CONTROL, w, "stop"), pack("stop", {"arm_id": arm_id})) for w in controls]
        answers = await asyncio.gather(*(asyncio.to_thread(self._ask, k, p) for k, p in asks))
        arm_ok = False
        if self.fleet.is_live(ARM, arm_id):
            wait = {"wait_s": settle_s} if settle_s > 0 else {}
            reply = await asyncio.to_thread(
                self._ask, verb_key(ARM, arm_id, "stop"), pack("stop", wait), 3.0 + settle_s
            )
            arm_ok = reply is not None and (settle_s <= 0 or bool(reply.get("idle")))
            if not arm_ok and settle_s > 0:
                log.warning("arm %s did not confirm it stopped within %.0f s", arm_id, settle_s)
        return sum(a is not None for a in answers), arm_ok

    def _ask(self, key: str, payload: bytes, timeout: float = 3.0) -> dict[str, Any] | None:
        """The body of the first reply from `key` ({} when not a frame); None: no answer."""
        carried = logs.attachment()
        for r in self.fleet.session.get(key, payload=payload, timeout=timeout, attachment=carried):
            if r.ok is not None:
                try:
                    return dict(unpack(r.ok.payload.to_bytes())[1])
                except WireError:
                    return {}
        return None

    def running(self) -> dict[str, str]:
        """Arm id -> the job running on it."""
        return dict(self._active)


async def _to_the_end(aw: Awaitable[T]) -> T:
    """Await `aw` to its end even when the awaiting task is cancelled again meanwhile (the
    caller re-raises the cancellation it is handling)."""
    task = asyncio.ensure_future(aw)
    while True:
        try:
            return await asyncio.shield(task)
        except asyncio.CancelledError:
            if task.done():
                return task.result()
