"""Safety in the adapter: command limiting (position, per-command step, pressure) and the
watchdog thread that stops everything when feedback goes stale or a driver reports a fault."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hyreach.actuation import ClipResult, clip_actuation
from hyreach.arm_description import N_JOINTS
from hyreach.se3 import Array


def limit_command(u: object, lower: Array, upper: Array, q_measured: Array | None = None,
                  max_step: float | None = None) -> ClipResult:  # fmt: skip
    """Validate `u` (9,) (rad, kPa), clip it into [lower, upper] (9,) and, when `max_step`
    (rad) is set, pull each joint target to within `max_step` of `q_measured` (6,) rad. The
    result says which entries changed; a malformed `u` raises `LimitError`."""
    clip = clip_actuation(u, lower, upper)
    if max_step is None or q_measured is None:
        return clip
    applied, clipped = clip.applied.copy(), np.asarray(clip.clipped, dtype=bool).copy()
    delta = applied[:N_JOINTS] - q_measured
    over = np.abs(delta) > max_step
    applied[:N_JOINTS] = np.where(over, q_measured + np.sign(delta) * max_step, applied[:N_JOINTS])
    clipped[:N_JOINTS] = clipped[:N_JOINTS] | over
    return ClipResult(applied=applied, clipped=clipped)


def velocity_problem(qd: Array, limit: float, margin: float) -> str | None:
    """A message when a measured joint speed (6,) rad/s exceeds `margin * limit`, else None."""
    fastest = int(np.argmax(np.abs(qd)))
    if abs(qd[fastest]) > margin * limit:
        return (
            f"joint {fastest + 1} moves at {abs(qd[fastest]):.3f} rad/s, over the "
            f"{limit:.3f} rad/s limit x {margin}"
        )
    return None


@dataclass(frozen=True)
class Feed:
    """One thing the watchdog watches: `last_heard()` (monotonic s) must be younger than
    `timeout_s`; `fault()` returns a reason or None."""

    name: str
    last_heard: Callable[[], float]
    timeout_s: float
    fault: Callable[[], str | None]


class Watchdog:
    """Checks every feed each `period_s`; the first problem calls `on_trip(reason)` once and
    latches until `clear()`. Staleness is only judged while `armed`."""

    def __init__(self, feeds: list[Feed], period_s: float, on_trip: Callable[[str], None],
                 extra: Callable[[], str | None] | None = None) -> None:  # fmt: skip
        self.feeds = feeds
        self.period_s = period_s
        self.on_trip = on_trip
        self.extra = extra
        self.armed = False
        self.reason: str | None = None
        self.tripped_at: float | None = None
        self._tripping = False
        self._closing = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="hardware-watchdog", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._closing.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def clear(self) -> None:
        with self._lock:
            self.reason = self.tripped_at = None
            self._tripping = False

    def check(self) -> str | None:
        """The first problem now, or None."""
        now = time.monotonic()
        for feed in self.feeds:
            problem = feed.fault()
            if problem is not None:
                return problem
            age = now - feed.last_heard()
            if self.armed and age > feed.timeout_s:
                return (
                    f"{feed.name} went stale: last heard {age:.3f} s ago, the watchdog "
                    f"allows {feed.timeout_s} s"
                )
        return self.extra() if self.extra is not None else None

    def trip(self, reason: str) -> None:
        """Latch `reason` and call `on_trip` once; `reason` becomes visible only after
        `on_trip` returned, so whoever sees it knows every device was told to stop."""
        with self._lock:
            if self._tripping:
                return
            self._tripping, self.tripped_at = True, time.monotonic()
        try:
            self.on_trip(reason)
        finally:
            self.reason = reason

    def _run(self) -> None:
        while not self._closing.wait(self.period_s):
            if self._tripping:
                continue
            try:
                problem = self.check()
            except Exception as exc:  # a driver's health check itself failed: stop all
                problem = f"health check failed: {exc}"
            if problem is not None:
                self.trip(problem)
