"""Evaluation-only scoring of a reach from the simulator's truth (the request's
`options.score_object`, on an arm that serves the `truth` verb).

The truth is read once after the reset, before EXPLORING (Init. Delta), once when the reach
has ended, DONE or FAILED, with the arm where it stopped (SR@2cm, SR@Touch, Trans. Err,
contacts), at the marks between stages, and after each waypoint of an execution, for its
rigid-contact count (the `end` event's `rigid_by_waypoint` and `rigid_first_waypoint`: which
waypoint a rigid link first touched something on). The values go only into the result and
`score` events; no stage reads them.

For the evaluation's figures a scored reach also keeps tip-camera frames as artifacts
`tip_start.png` (home, before EXPLORING), `tip_mid1.png`, `tip_mid2.png` (after the waypoints
a third and two thirds along the path) and `tip_end.png`: the tip camera's image, rendered by
the truth verb from the camera's true pose. A `capture` would read the pose sensor and draw its
noise, and a picture taken while the execution runs would then change, by when it came, every
sensed pose after it: a scored reach would not repeat, nor match the same reach unscored."""

from __future__ import annotations

import asyncio
import time
from typing import Any

from hyreach.errors import HyReachError, SceneError
from hyreach.scoring import TruthSnapshot, sr_2cm, sr_touch
from server.orchestrator.context import ArmLink, JobContext, ReachFailedError
from server.orchestrator.pictures import png
from workers.arm.messages import CAP_TRUTH_VERB


def _facts(s: TruthSnapshot) -> dict[str, Any]:
    return {
        "goal": s.goal,
        "surface_distance_cm": round(100 * s.surface_distance_m, 3),
        "visible_pixels": s.visible_pixels,
        "tip_contact": s.tip_contact,
        "tip_position_m": s.tip_position_m,
        "rigid_contacts": s.tally.rigid_motions,
        "soft_contacts": s.tally.soft_motions,
        "max_soft_links": s.tally.max_soft_links,
        "rigid_objects": list(s.tally.rigid_objects),
        "rigid_parts": list(s.tally.rigid_parts),
        "soft_objects": list(s.tally.soft_objects),
        "self_contacts": s.tally.self_motions,
        "self_pairs": list(s.tally.self_pairs),
    }


class Scorer:
    """Reads the arm's truth for `ctx.request.options.score_object`; fills `ctx.scored`."""

    def __init__(self, ctx: JobContext, arm: ArmLink, name: str) -> None:
        self.ctx, self.arm, self.name = ctx, arm, name
        self.available = False
        self.seconds = 0.0  # time spent scoring (kept out of the reach's own timings)
        self._frames: list[asyncio.Task[None]] = []
        self._mid: dict[int, str] = {}
        self._rigid: list[asyncio.Task[tuple[int, int]]] = []  # (waypoint, rigid motions)
        self._rigid_before: int | None = None  # rigid motions at the execution's mark

    async def frame(self, label: str) -> None:
        """Store the tip camera's current frame as artifact tip_<label>.png (best effort)."""
        t0 = time.perf_counter()
        try:
            view = await asyncio.wait_for(self.arm.run("truth_frame"), self.ctx.timeouts.arm_query)
        except (HyReachError, TimeoutError):
            return
        finally:
            self.seconds += time.perf_counter() - t0
        name = f"tip_{label}.png"
        self.ctx.store.put_artifact(self.ctx.job_id, name, "image/png", png(view.rgb))
        self.ctx.emit("artifact", name=name, artifact=f"/reach/{self.ctx.job_id}/artifacts/{name}")

    def on_waypoint(self, index: int, of: int) -> None:
        """Called (on the loop) when waypoint `index` of `of` is done: the middle frames."""
        if not self._mid:
            marks = sorted({max(0, round(of * k / 3) - 1) for k in (1, 2)} - {of - 1})
            self._mid = {i: f"mid{n + 1}" for n, i in enumerate(marks)} or {-1: ""}
        label = self._mid.pop(index, None)
        if label:
            self._frames.append(asyncio.ensure_future(self.frame(label)))
        if self.available:
            self._rigid.append(asyncio.ensure_future(self._rigid_after(index)))

    async def _rigid_after(self, index: int) -> tuple[int, int]:
        """(waypoint `index`, the truth's rigid-contact motions so far; -1 unread)."""
        try:
            return index, (await self._snapshot()).tally.rigid_motions
        except (HyReachError, TimeoutError):
            return index, -1

    async def _snapshot(self) -> TruthSnapshot:
        t0 = time.perf_counter()
        try:
            snap: TruthSnapshot = await asyncio.wait_for(
                self.arm.run("truth_snapshot", self.name), self.ctx.timeouts.arm_query
            )
            return snap
        finally:
            self.seconds += time.perf_counter() - t0

    async def start(self) -> None:
        """Before EXPLORING: is truth served, is the object there; Init. Delta."""
        t0 = time.perf_counter()
        info = await self.arm.run("describe")
        self.seconds += time.perf_counter() - t0
        if CAP_TRUTH_VERB not in info.capabilities:
            self.ctx.emit(
                "score",
                phase="start",
                available=False,
                why=f"arm {self.arm.arm_id} does not serve the truth verb (--expose-truth)",
            )
            return
        try:
            snap = await self._snapshot()
        except SceneError as exc:
            raise ReachFailedError(f"score_object: {exc}") from None
        self.available = True
        await self.frame("start")
        self.ctx.scored.update(
            scored_object=self.name, init_delta_cm=round(100 * snap.surface_distance_m, 3)
        )
        self.ctx.emit("score", phase="start", available=True, **_facts(snap))

    async def mark(self, phase: str) -> None:
        """A `score` event with the contact tally so far (e.g. before EXECUTING, so that the
        execution's own contacts can be told from the exploration's); best effort."""
        if not self.available:
            return
        try:
            snap = await self._snapshot()
        except (HyReachError, TimeoutError):
            return
        if phase == "executing":
            self._rigid_before = snap.tally.rigid_motions
        self.ctx.emit("score", phase=phase, available=True, **_facts(snap))

    async def finish(self, failed: bool = False) -> None:
        """After the reach (DONE, or FAILED with `failed`): the scores. Never raises after a
        failure (the reach's own reason wins)."""
        if not self.available:
            return
        if self._frames:
            await asyncio.gather(*self._frames, return_exceptions=True)
        rigid = sorted(r for r in await asyncio.gather(*self._rigid) if r[1] >= 0)
        self._rigid = []
        before = self._rigid_before
        first = next((i for i, n in rigid if before is not None and n > before), None)
        try:
            snap = await self._snapshot()
        except (HyReachError, TimeoutError) as exc:
            if not failed:
                raise
            self.ctx.emit("score", phase="end", available=False, why=str(exc))
            return
        self.ctx.scored.update(
            sr_2cm=sr_2cm(snap),
            sr_touch=sr_touch(snap),
            trans_err_cm=round(100 * max(0.0, snap.surface_distance_m), 3),
            rigid_contacts=snap.tally.rigid_motions,
            soft_contacts=snap.tally.soft_motions,
        )
        self.ctx.emit(
            "score",
            phase="end",
            available=True,
            failed=failed,
            sr_2cm=sr_2cm(snap),
            sr_touch=sr_touch(snap),
            actuation=await self._actuation(),
            rigid_by_waypoint=[list(r) for r in rigid],
            rigid_first_waypoint=first,
            **_facts(snap),
        )
        await self.frame("end")

    async def _actuation(self) -> list[float] | None:
        """The arm's joint readings and pressures now (9,), for the evaluation's pictures."""
        try:
            js = await asyncio.wait_for(self.arm.run("joint_state"), self.ctx.timeouts.arm_query)
        except (HyReachError, TimeoutError):
            return None
        return [float(x) for x in (*js.positions, *js.pressures)]
