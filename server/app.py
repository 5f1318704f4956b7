"""The FastAPI app: `create_app(settings)`; its lifespan opens the store, the zenoh session and
the job manager, and recovers the jobs a previous gateway left running (their arms are stopped
first, then the jobs are FAILED "interrupted")."""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import zenoh
from fastapi import Depends, FastAPI, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.deps import Gateway, require_key
from server.events import EventBus
from server.fleet import Fleet
from server.limits import BodyLimit
from server.metrics import Metrics
from server.operator_page import mount_operator_page
from server.orchestrator import JobManager
from server.routes import arms, events, health, reach
from server.schemas import ErrorBody
from server.settings import GatewaySettings
from server.store import JobStore
from workers.runtime import logs
from workers.runtime.session import ZenohSettings, open_session
from workers.runtime.warmup import warm

log = logging.getLogger(__name__)
VERSION = "0.1.0"


def _zenoh_settings(s: GatewaySettings) -> ZenohSettings:
    if s.embed_hub:  # the gateway is the hub the loopback peers connect to
        return ZenohSettings(mode="router", connect=(), listen=(s.embed_hub,))
    return s.zenoh


def create_app(settings: GatewaySettings | None = None) -> FastAPI:
    """The gateway app; settings from the environment when not given."""
    cfg = settings or GatewaySettings()  # (api_key from the environment)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        warm("gateway")  # the safe-moves kernels, before the first reach needs them
        store = JobStore(cfg.db_path)
        session: zenoh.Session = open_session(_zenoh_settings(cfg))
        fleet = Fleet(session)
        metrics: Metrics = app.state.metrics
        bus = EventBus(store, lambda ev: metrics.events.labels(ev.type).inc())
        manager = JobManager(store, bus, fleet, cfg, metrics)
        n = await manager.recover()  # stops the arms those jobs had first
        if n:
            log.warning("%d job(s) left running by a previous gateway are now FAILED", n)
        app.state.gateway = Gateway(cfg, store, bus, fleet, manager, metrics)
        logs.event(log, "gateway.up", gateway_id=manager.gateway_id, recovered=n)
        try:
            yield
        finally:
            logs.event(log, "gateway.down", gateway_id=manager.gateway_id)
            await manager.shutdown()
            fleet.close()
            session.close()
            store.close()

    app = FastAPI(
        title="HyReach gateway",
        version=VERSION,
        description="Reach objects named in plain words with a hybrid rigid-soft arm. Every "
        "route but /healthz, /readyz and the operator page's files (/, /ui/*) needs the "
        "X-API-Key header (WebSocket: the header, or the subprotocol hyreach.key.<base64url "
        "of the key> offered beside hyreach, or ?api_key=).",
        lifespan=lifespan,
        openapi_url=None,  # served below behind the key; no /docs or /redoc pages
        docs_url=None,
        redoc_url=None,
    )
    app.state.metrics = Metrics()
    keyed = [Depends(require_key)]
    app.include_router(health.router)
    unauthorized: dict[int | str, dict[str, Any]] = {
        401: {"model": ErrorBody, "description": "missing or invalid API key"}
    }
    app.include_router(reach.router, dependencies=keyed, responses=unauthorized)
    app.include_router(arms.router, dependencies=keyed, responses=unauthorized)
    app.include_router(events.router)  # checks the key itself (WS close 1008)

    @app.get(
        "/metrics",
        dependencies=keyed,
        tags=["health"],
        response_class=Response,
        responses={200: {"content": {"text/plain": {}}}, **unauthorized},
    )
    async def metrics_route(request: Request) -> Response:
        """Prometheus metrics."""
        data = generate_latest(request.app.state.metrics.registry)
        return Response(data, media_type=CONTENT_TYPE_LATEST)

    @app.get("/openapi.json", dependencies=keyed, include_in_schema=False)
    async def openapi_document() -> JSONResponse:
        """This document (as committed in openapi/ by `hyreach openapi`)."""
        return JSONResponse(app.openapi())

    @app.exception_handler(RequestValidationError)
    async def bad_input(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [
            {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": e.get("type")}
            for e in exc.errors()
        ]
        return JSONResponse({"detail": errors}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(exc.headers or {})
        if exc.status_code == 405:  # Allow: every method of every route on this path
            methods: set[str] = set()
            for route in request.app.routes:
                match, _ = route.matches({**request.scope, "method": "GET"})
                if match != Match.NONE and isinstance(route, APIRoute):
                    methods |= route.methods or set()
            headers["Allow"] = ", ".join(sorted(methods))
        return JSONResponse({"detail": exc.detail}, exc.status_code, headers=headers)

    if cfg.operator_page:
        mount_operator_page(app)
    if cfg.cors_origins:  # the page is same-origin; other origins only when listed
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(cfg.cors_origins),
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["X-API-Key", "Content-Type"],
        )
    app.add_middleware(Measure)
    app.add_middleware(BodyLimit, max_bytes=cfg.max_body_bytes, timeout_s=cfg.body_timeout_s)
    return app


class Measure:
    """Pure ASGI middleware: request count and latency per route template and status."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()
        status = 500

        async def tracked(msg: Message) -> None:
            nonlocal status
            if msg["type"] == "http.response.start":
                status = msg["status"]
            await send(msg)

        try:
            await self.app(scope, receive, tracked)
        finally:
            route = scope.get("route")
            path = getattr(route, "path", "unmatched")
            m: Metrics = scope["app"].state.metrics
            m.requests.labels(scope["method"], path, str(status)).inc()
            m.latency.labels(scope["method"], path).observe(time.perf_counter() - t0)
