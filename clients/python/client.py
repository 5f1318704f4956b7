"""Sync and async clients of the gateway. Jobs and events come back as the gateway's own
schemas (`server.schemas`); `events()` reconnects with `?after=` the last sequence number
seen, so a dropped stream loses nothing and repeats nothing, backing off exponentially while
the gateway is unreachable, up to a deadline."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Iterator
from typing import Any

import httpx
import websockets
from websockets.exceptions import ConnectionClosed, InvalidMessage, InvalidStatus

from hyreach.errors import HyReachError
from server.schemas import JobPage, ReachEvent, ReachJob, ReachOptions, ReachRequest, StopReply

__all__ = ["AsyncHyReachClient", "GatewayError", "HyReachClient", "ReachJob"]
TERMINAL = {"DONE", "FAILED", "CANCELLED"}
WS_POLICY, WS_NORMAL = 1008, 1000
FIRST_BACKOFF_S, MAX_BACKOFF_S = 0.25, 5.0
EVENTS_DEADLINE_S = 60.0


class GatewayError(HyReachError):
    """The gateway answered with an error: `status` and its `detail` (as sent: a text, or for a
    422 a list of field errors, which the message shows as `field: why` lines joined by `; `)."""

    def __init__(self, status: int, detail: object) -> None:
        super().__init__(f"HTTP {status}: {_detail_text(detail)}")
        self.status, self.detail = status, detail


def _detail_text(detail: object) -> str:
    """A 422's field errors as `goal: why; options.tau: why`; any other detail as it is."""
    if not isinstance(detail, list) or not all(isinstance(e, dict) for e in detail):
        return str(detail)
    out = []
    for e in detail:
        loc = [str(part) for part in e.get("loc", ())]
        where = ".".join(loc[1:] if loc[:1] == ["body"] else loc)
        out.append(f"{where}: {e.get('msg', '')}" if where else str(e.get("msg", "")))
    return "; ".join(out)


def _check(r: httpx.Response) -> Any:
    if r.status_code >= 400:
        try:
            detail = r.json().get("detail", r.text)
        except ValueError:
            detail = r.text
        raise GatewayError(r.status_code, detail)
    return r.json() if r.headers.get("content-type", "").startswith("application/json") else r


def _request(goal: str, arm_id: str, scene: str | None, seed: int, options: dict[str, Any] | None):
    return ReachRequest(
        goal=goal, arm_id=arm_id, scene=scene, seed=seed, options=ReachOptions(**(options or {}))
    ).model_dump(mode="json", exclude_none=True)


def _ws_url(base: str, job_id: str, after: int) -> str:
    return base.replace("http", "ws", 1).rstrip("/") + f"/reach/{job_id}/events?after={after}"


class _Backoff:
    """Waits between reconnections: `FIRST_BACKOFF_S` doubling up to `MAX_BACKOFF_S`, until
    `deadline` s have passed since the first failure after the last event received."""

    def __init__(self, job_id: str, deadline: float) -> None:
        self.job_id, self.deadline = job_id, deadline
        self.failures, self.since = 0, 0.0

    def reset(self) -> None:
        self.failures = 0

    def delay(self) -> float:
        """Seconds to wait before the next try; `GatewayError` once past the deadline."""
        now = time.monotonic()
        if self.failures == 0:
            self.since = now
        left = self.deadline - (now - self.since)
        if left <= 0:
            raise GatewayError(
                0, f"event stream of {self.job_id} lost for {self.deadline:g} s; giving up"
            )
        self.failures += 1
        return min(MAX_BACKOFF_S, FIRST_BACKOFF_S * 2 ** (self.failures - 1), left)


class HyReachClient:
    """Blocking client: `reach()`, `job()`, `jobs()`, `cancel()`, `stop_arm()`, `workers()`,
    `events()` (an iterator over the job's events until its final one), `artifact()`."""

    def __init__(self, url: str, api_key: str, timeout: float = 30.0) -> None:
        self.url, self.api_key = url.rstrip("/"), api_key
        self._http = httpx.Client(
            base_url=self.url, headers={"X-API-Key": api_key}, timeout=timeout
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> HyReachClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reach(
        self,
        goal: str,
        arm_id: str = "arm0",
        scene: str | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> ReachJob:
        body = _request(goal, arm_id, scene, seed, options)
        return ReachJob.model_validate(_check(self._http.post("/reach", json=body)))

    def job(self, job_id: str) -> ReachJob:
        return ReachJob.model_validate(_check(self._http.get(f"/reach/{job_id}")))

    def jobs(self, offset: int = 0, limit: int = 50) -> JobPage:
        return JobPage.model_validate(
            _check(self._http.get("/reach", params={"offset": offset, "limit": limit}))
        )

    def cancel(self, job_id: str) -> ReachJob:
        return ReachJob.model_validate(_check(self._http.delete(f"/reach/{job_id}")))

    def stop_arm(self, arm_id: str) -> StopReply:
        return StopReply.model_validate(_check(self._http.post(f"/arms/{arm_id}/stop")))

    def workers(self) -> dict[str, list[str]]:
        return dict(_check(self._http.get("/workers"))["workers"])

    def artifacts(self, job_id: str) -> list[str]:
        return list(_check(self._http.get(f"/reach/{job_id}/artifacts")))

    def artifact(self, job_id: str, name: str) -> bytes:
        r = self._http.get(f"/reach/{job_id}/artifacts/{name}")
        _check(r)
        return r.content

    def wait(self, job_id: str, timeout: float = 600.0, poll: float = 0.5) -> ReachJob:
        """Poll until the job has ended."""
        t0 = time.time()
        while True:
            job = self.job(job_id)
            if job.state.value in TERMINAL:
                return job
            if time.time() - t0 > timeout:
                raise TimeoutError(f"job {job_id} still {job.state.value} after {timeout:.0f} s")
            time.sleep(poll)

    def events(
        self, job_id: str, after: int = 0, deadline: float = EVENTS_DEADLINE_S
    ) -> Iterator[ReachEvent]:
        """The job's events after `after`, live, until its final event; nothing more (and no
        wait) when the job has already ended with no event after `after`. A dropped stream, an
        unreachable gateway (restarting, say) or a handshake cut short (a gateway killed or
        coming up while it was answering) is retried from the last event seen, waiting
        0.25 s, then twice as long each time up to 5 s, until `deadline` seconds (default 60)
        have passed since the first failure after the last event received; then
        `GatewayError` (status 0). A refusal (the key, an unknown job, a bad `after`) raises
        `GatewayError` at once."""
        from websockets.sync.client import connect

        last, backoff = after, _Backoff(job_id, deadline)
        while True:
            try:
                with connect(
                    _ws_url(self.url, job_id, last), additional_headers={"X-API-Key": self.api_key}
                ) as ws:
                    for text in ws:
                        ev = ReachEvent.model_validate_json(text)
                        last = ev.seq
                        backoff.reset()
                        yield ev
                        if ev.type == "final":
                            return
                if ws.close_code == WS_NORMAL:  # the job has ended: nothing after `last`
                    return
                # closed otherwise before the final event (a restarting gateway): reconnect
            except ConnectionClosed as exc:
                _closed(exc)
            except InvalidStatus as exc:
                _refused(exc)
            except InvalidMessage:  # the handshake cut short: a gateway going down or up
                pass
            except OSError:
                pass
            time.sleep(backoff.delay())


def _closed(exc: ConnectionClosed) -> None:
    rcvd = exc.rcvd
    if rcvd is not None and rcvd.code == WS_POLICY:
        raise GatewayError(401, rcvd.reason or "missing or invalid API key") from None
    if rcvd is not None and rcvd.code in (4400, 4404):
        raise GatewayError(rcvd.code - 4000, rcvd.reason) from None


def _refused(exc: InvalidStatus) -> None:
    """A handshake answered 4xx (a bad `after`, say) is final; anything else is retried."""
    r = exc.response
    if 400 <= r.status_code < 500 and r.status_code != 429:
        try:
            detail = json.loads(r.body or b"{}").get("detail", "")
        except ValueError:
            detail = (r.body or b"").decode(errors="replace")
        raise GatewayError(r.status_code, detail or r.reason_phrase) from None


class AsyncHyReachClient:
    """The same calls as `HyReachClient`, awaitable; `events()` is an async iterator."""

    def __init__(self, url: str, api_key: str, timeout: float = 30.0) -> None:
        self.url, self.api_key = url.rstrip("/"), api_key
        self._http = httpx.AsyncClient(
            base_url=self.url, headers={"X-API-Key": api_key}, timeout=timeout
        )

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncHyReachClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def reach(
        self,
        goal: str,
        arm_id: str = "arm0",
        scene: str | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> ReachJob:
        body = _request(goal, arm_id, scene, seed, options)
        return ReachJob.model_validate(_check(await self._http.post("/reach", json=body)))

    async def job(self, job_id: str) -> ReachJob:
        return ReachJob.model_validate(_check(await self._http.get(f"/reach/{job_id}")))

    async def cancel(self, job_id: str) -> ReachJob:
        return ReachJob.model_validate(_check(await self._http.delete(f"/reach/{job_id}")))

    async def stop_arm(self, arm_id: str) -> StopReply:
        return StopReply.model_validate(_check(await self._http.post(f"/arms/{arm_id}/stop")))

    async def workers(self) -> dict[str, list[str]]:
        return dict(_check(await self._http.get("/workers"))["workers"])

    async def events(
        self, job_id: str, after: int = 0, deadline: float = EVENTS_DEADLINE_S
    ) -> AsyncIterator[ReachEvent]:
        """As `HyReachClient.events`: the same end, backoff and `deadline`."""
        last, backoff = after, _Backoff(job_id, deadline)
        while True:
            try:
                async with websockets.connect(
                    _ws_url(self.url, job_id, last), additional_headers={"X-API-Key": self.api_key}
                ) as ws:
                    async for text in ws:
                        ev = ReachEvent.model_validate_json(text)
                        last = ev.seq
                        backoff.reset()
                        yield ev
                        if ev.type == "final":
                            return
                if ws.close_code == WS_NORMAL:  # the job has ended: nothing after `last`
                    return
                # closed otherwise before the final event (a restarting gateway): reconnect
            except ConnectionClosed as exc:
                _closed(exc)
            except InvalidStatus as exc:
                _refused(exc)
            except InvalidMessage:  # the handshake cut short: a gateway going down or up
                pass
            except OSError:
                pass
            await asyncio.sleep(backoff.delay())
