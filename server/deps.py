"""The gateway's shared state and its typed dependencies (`Annotated` + `Depends`)."""

from __future__ import annotations

import base64
import binascii
import hmac
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Request, Security, WebSocket
from fastapi.security import APIKeyHeader

from server.events import EventBus
from server.fleet import Fleet
from server.metrics import Metrics
from server.orchestrator import JobManager
from server.schemas import ReachJob
from server.settings import GatewaySettings
from server.store import JobStore, StoredJob

API_KEY_HEADER = "X-API-Key"
_key_header = APIKeyHeader(name=API_KEY_HEADER, auto_error=False, description="the gateway key")


@dataclass
class Gateway:
    settings: GatewaySettings
    store: JobStore
    bus: EventBus
    fleet: Fleet
    manager: JobManager
    metrics: Metrics


def get_gateway(request: Request) -> Gateway:
    gw: Gateway = request.app.state.gateway
    return gw


GatewayDep = Annotated[Gateway, Depends(get_gateway)]


def key_ok(settings: GatewaySettings, given: str | None) -> bool:
    expected = settings.api_key.get_secret_value().encode()
    return given is not None and hmac.compare_digest(given.encode("utf-8", "replace"), expected)


def require_key(gw: GatewayDep, key: Annotated[str | None, Security(_key_header)]) -> None:
    """401 unless the request carries the gateway's API key in X-API-Key."""
    if not key_ok(gw.settings, key):
        raise HTTPException(
            401,
            "missing or invalid API key (header X-API-Key)",
            headers={"WWW-Authenticate": "ApiKey"},
        )


WS_PROTOCOL = "hyreach"  # the subprotocol the gateway answers with
WS_KEY_PROTOCOL = "hyreach.key."  # + the key, base64url (padding optional)


def ws_protocols(websocket: WebSocket) -> list[str]:
    """The subprotocols the client offered (Sec-WebSocket-Protocol), in order."""
    raw = websocket.headers.get("sec-websocket-protocol", "")
    return [p.strip() for p in raw.split(",") if p.strip()]


def ws_key(websocket: WebSocket) -> str | None:
    """A WebSocket's key: the X-API-Key header; from a browser, which cannot set headers, the
    offered subprotocol `hyreach.key.<base64url of the key>` (beside `hyreach`, which the
    gateway answers with), so the key is never in a URL that a log records; `?api_key=` is
    still read for older clients."""
    for p in ws_protocols(websocket):
        if p.startswith(WS_KEY_PROTOCOL):
            text = p[len(WS_KEY_PROTOCOL) :]
            try:
                return base64.urlsafe_b64decode(text + "=" * (-len(text) % 4)).decode()
            except (binascii.Error, UnicodeDecodeError):
                return None
    return websocket.headers.get(API_KEY_HEADER) or websocket.query_params.get("api_key")


def ws_subprotocol(websocket: WebSocket) -> str | None:
    """The subprotocol to accept with: `hyreach` when offered, else none."""
    return WS_PROTOCOL if WS_PROTOCOL in ws_protocols(websocket) else None


def job_view(job: StoredJob) -> ReachJob:
    return ReachJob(
        id=job.id,
        state=job.state,
        request=job.request,
        created=job.created,
        updated=job.updated,
        reason=job.reason,
        result=job.result,
        last_seq=job.last_seq,
        url=f"/reach/{job.id}",
        events_url=f"/reach/{job.id}/events",
    )
