"""EXECUTING: the plan's tip poses sent to a control worker, which drives the arm in closed
loop; its per-waypoint progress frames become `waypoint` events. When the control worker goes
away mid-path, the arm is stopped and another live control worker carries on from the first
waypoint not yet done; with none left the job fails with that reason."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from hyreach.wire import WireError, pack, unpack
from server.orchestrator.context import CONTROL, ArmLink, JobContext, ReachFailedError
from server.schemas import JobState
from workers.control.motion_guard import GuardSpec
from workers.runtime.client import WorkerUnavailableError

STEP_BUDGET_S = 1.5  # s: generous wall time per control step, for the execute timeout


@dataclass
class Execution:
    """What was executed: per-waypoint summaries in path order and whether it was stopped."""

    waypoints: dict[int, dict[str, Any]] = field(default_factory=dict)
    stopped: bool = False
    workers: list[str] = field(default_factory=list)

    @property
    def done(self) -> int:
        """Waypoints finished (reached or given up), counted from the first."""
        n = 0
        while n in self.waypoints:
            n += 1
        return n


def _timeout(ctx: JobContext, n: int) -> float:
    # ExecutorConfig defaults: 20 for the last waypoint, 6 for the others, 16 for the approach
    steps = 20 + 6 * n + 16
    return min(ctx.timeouts.execute, 30.0 + STEP_BUDGET_S * steps)


async def execute(
    ctx: JobContext,
    arm: ArmLink,
    tip_poses: Array,
    on_waypoint: Callable[[int, int], None] | None = None,
    actuations: Array | None = None,
    approach_m: float = 0.0,
    guard: tuple[GuardSpec, OccupancyGrid] | None = None,
) -> Execution:
    """Run the path `tip_poses` (K, 4, 4), world T_world_tip; returns when it ends. With the
    planned `actuations` (K, 9) the control worker feeds them forward (the body takes the
    planned shape) and closes the loop on the last waypoint; with `approach_m` > 0 it then
    advances the tip up to that far along the last waypoint's tangent, stopping at a sensed
    stall (`workers.control.guarded`). With a `guard` (its spec and perception's grid) every
    move the closed loop commands off the planned configurations is checked in that grid first
    (`workers.control.motion_guard`). `on_waypoint(index, of)` is called on the loop after
    each waypoint's event."""
    ctx.enter(JobState.EXECUTING, waypoints=len(tip_poses))
    loop = asyncio.get_running_loop()
    run = Execution()
    offset = 0

    def on_progress(body: dict[str, Any]) -> None:
        i = offset + int(body["index"])
        if i in run.waypoints:
            return
        summary = {
            k: body.get(k)
            for k in (
                "reached",
                "steps",
                "position_error_m",
                "orientation_error_deg",
                "advanced_m",
                "contact",
                "refused",
                "rejected",
                "trace",
            )
        }
        run.waypoints[i] = summary
        ctx.emit("waypoint", index=i, of=len(tip_poses), target_m=tip_poses[i][:3, 3], **summary)
        if on_waypoint is not None:
            on_waypoint(i, len(tip_poses))

    def on_sample(sample: zenoh.Sample) -> None:
        try:
            kind, body, _ = unpack(sample.payload.to_bytes())
        except WireError:
            return
        if kind == "waypoint_progress" and body.get("arm_id") == arm.arm_id:
            loop.call_soon_threadsafe(on_progress, body)

    sub = ctx.fleet.session.declare_subscriber(f"hyreach/{CONTROL}/*/progress", on_sample)
    try:
        with ctx.timed("executing"):
            while run.done < len(tip_poses):
                offset = run.done
                rest = np.ascontiguousarray(tip_poses[offset:], dtype=float)
                live = [w for w in ctx.fleet.live(CONTROL)[CONTROL] if w not in run.workers]
                if not live:
                    who = ", ".join(run.workers)
                    raise ReachFailedError(
                        f"control worker {who} went away mid-path and no other is live"
                        if who
                        else "no live control worker"
                    )
                wid = live[0]
                run.workers.append(wid)
                arrays = {"waypoints": rest}
                if actuations is not None:
                    arrays["actuations"] = np.ascontiguousarray(actuations[offset:], dtype=float)
                config = {"approach": {"depth_m": approach_m}}
                body: dict[str, Any] = {"arm_id": arm.arm_id, "config": config}
                if ctx.owner is not None:  # the worker aborts the moment the job's token drops
                    body["owner"] = ctx.owner
                if guard is not None:
                    body["guard"] = guard[0].model_dump()
                    arrays["grid_states"] = np.ascontiguousarray(guard[1].states, np.uint8)
                payload = pack("execute", body, arrays)
                ctx.emit("execution", worker=wid, started=True, from_index=offset)
                t0 = time.perf_counter()
                try:
                    _, data = await ctx.fleet.call(
                        CONTROL, "execute", payload, _timeout(ctx, len(rest)), worker_id=wid
                    )
                except WorkerUnavailableError as exc:
                    ctx.on_failover(CONTROL, wid, str(exc))
                    await _halt(ctx, arm)
                    continue
                finally:
                    ctx.spend("call.control.execute", time.perf_counter() - t0)
                _, body, _ = unpack(data)
                ctx.spend_all("worker.control", body.get("timings") or {})
                await asyncio.sleep(0.05)  # the last progress frames may trail the reply
                for w in body.get("waypoints", []):
                    on_progress(w)
                run.stopped = bool(body.get("stopped"))
                ctx.emit(
                    "execution",
                    worker=wid,
                    reached=bool(body.get("reached")),
                    stopped=run.stopped,
                    steps=int(body.get("steps", 0)),
                    from_index=offset,
                    started=False,
                )
                if run.stopped:
                    break
    finally:
        sub.undeclare()
    return run


async def _halt(ctx: JobContext, arm: ArmLink) -> None:
    """Stop the arm's motion in progress (best effort) and let it settle briefly."""
    with contextlib.suppress(Exception):  # best effort: the next call reports a real failure
        await asyncio.wait_for(arm.run("stop"), ctx.timeouts.arm_query)
    await asyncio.sleep(0.5)
