"""WS /reach/{id}/events?after=N: the job's events after N from the store, then live ones,
each once, in order; the stream closes (1000) after the `final` event, or at once when the job
has ended and nothing after N is left. A malformed `after` (not an integer from 0 to 2**63 - 1)
or job id is refused before the handshake (HTTP 400 naming it). The key comes as the X-API-Key
header or, from a browser, as the subprotocol `hyreach.key.<base64url>` offered beside
`hyreach` (`server.deps.ws_key`). Without the key the socket closes with 1008 (policy
violation); an unknown job closes with 4404."""

from __future__ import annotations

import asyncio
import re

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse
from starlette.websockets import WebSocketState

from server.deps import Gateway, key_ok, ws_key, ws_subprotocol
from server.schemas import ReachEvent

router = APIRouter(tags=["reach"])
_JOB = re.compile(r"^[0-9a-f]{32}$")
_AFTER = re.compile(r"^[0-9]{1,19}$")
MAX_SEQ = 2**63 - 1  # the store's integers
POLICY_VIOLATION, NOT_FOUND = 1008, 4404


def _bad_request(job_id: str, after: str) -> str | None:
    if not _AFTER.match(after) or int(after) > MAX_SEQ:
        return f"after must be an integer from 0 to {MAX_SEQ} (got {after[:40]!r})"
    if not _JOB.match(job_id):
        return "the job id must be 32 hex digits"
    return None


@router.websocket("/reach/{job_id}/events")
async def events(websocket: WebSocket, job_id: str) -> None:
    gw: Gateway = websocket.app.state.gateway
    after_text = websocket.query_params.get("after", "0")
    bad = _bad_request(job_id, after_text)
    if bad is not None:
        await websocket.send_denial_response(JSONResponse({"detail": bad}, status_code=400))
        return
    after = int(after_text)
    await websocket.accept(subprotocol=ws_subprotocol(websocket))
    if not key_ok(gw.settings, ws_key(websocket)):
        await websocket.close(POLICY_VIOLATION, "missing or invalid API key")
        return
    if gw.store.get(job_id) is None:
        await websocket.close(NOT_FOUND, f"no job {job_id}")
        return
    gw.metrics.websockets.inc()
    try:
        await _stream(gw, websocket, job_id, after)
    except WebSocketDisconnect:
        pass
    finally:
        gw.metrics.websockets.dec()


async def _stream(gw: Gateway, ws: WebSocket, job_id: str, after: int) -> None:
    with gw.bus.subscribe(job_id) as queue:  # subscribe first: nothing falls between
        last = after

        async def send(ev: ReachEvent) -> bool:
            nonlocal last
            if ev.seq <= last:
                return False
            await ws.send_text(ev.model_dump_json())
            last = ev.seq
            return ev.type == "final"

        for ev in gw.store.events(job_id, after):
            if await send(ev):
                await ws.close(1000)
                return
        job = gw.store.get(job_id)
        if job is not None and job.state.terminal:  # ended: what is left is already queued
            while not queue.empty():
                if await send(queue.get_nowait()):
                    break
            await ws.close(1000, f"the job has ended: no event after {last}")
            return
        closed = asyncio.ensure_future(_until_closed(ws))
        try:
            while True:
                getter = asyncio.ensure_future(queue.get())
                done, _ = await asyncio.wait({getter, closed}, return_when=asyncio.FIRST_COMPLETED)
                if closed in done:
                    getter.cancel()
                    return
                if await send(getter.result()):
                    break
        finally:
            closed.cancel()
        if ws.client_state == WebSocketState.CONNECTED:
            await ws.close(1000)


async def _until_closed(ws: WebSocket) -> None:
    """Returns when the client closes (anything it sends is ignored)."""
    while True:
        msg = await ws.receive()
        if msg["type"] == "websocket.disconnect":
            return
