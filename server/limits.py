"""Requests bounded in size and time. `BodyLimit`, a pure ASGI middleware, answers 413 when a
body is (or, chunked, turns out to be) larger than the limit and 408 when its next part does
not arrive in time, before the route has it. `server_config` is how the gateway runs under
uvicorn: a connection whose request headers are not complete in time is dropped
(`HeaderTimeout`), an idle keep-alive one too."""

from __future__ import annotations

import asyncio
import json

import uvicorn
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from server.settings import GatewaySettings

CLOSE = {"Connection": "close"}  # the rest of an unread body is never parsed as a request
KEEP_ALIVE_S = 5  # an idle keep-alive connection is closed after this


class BodyLimit:
    def __init__(self, app: ASGIApp, max_bytes: int, timeout_s: float = 10.0) -> None:
        self.app, self.max_bytes, self.timeout_s = app, max_bytes, timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    too_big = int(value) > self.max_bytes
                except ValueError:
                    too_big = True
                if too_big:
                    await self._reject(send)
                    return
        seen = 0
        complete = started = False

        async def limited() -> Message:
            # raised in the route's body read, these become its 413 / 408 response
            nonlocal seen, complete
            if complete:  # after the body: only a disconnect is left to wait for
                return await receive()
            try:
                msg = await asyncio.wait_for(receive(), self.timeout_s)
            except TimeoutError:
                raise HTTPException(
                    408, f"request body not received within {self.timeout_s:g} s", CLOSE
                ) from None
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max_bytes:
                    raise _TooLargeError(413, f"request body over {self.max_bytes} bytes", CLOSE)
                complete = not msg.get("more_body", False)
            return msg

        async def tracked(msg: Message) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, limited, tracked)
        except _TooLargeError:  # a route that let it through
            if not started:
                await self._reject(send)

    async def _reject(self, send: Send) -> None:
        body = json.dumps({"detail": f"request body over {self.max_bytes} bytes"}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


class _TooLargeError(HTTPException):
    pass


class HeaderTimeout(HttpToolsProtocol):
    """uvicorn's HTTP/1.1 protocol, dropping a connection whose request headers are not
    complete within `header_timeout_s` of the connection or of the request's first byte (a
    client that sends half a request is not held open)."""

    header_timeout_s = 5.0
    _header_timer: asyncio.TimerHandle | None = None

    def _arm_header_timer(self) -> None:
        if self._header_timer is None:
            self._header_timer = self.loop.call_later(self.header_timeout_s, self._headers_late)

    def _disarm_header_timer(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_late(self) -> None:
        self._header_timer = None
        if not self.transport.is_closing():
            self.transport.close()

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_header_timer()

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._arm_header_timer()

    def on_headers_complete(self) -> None:
        self._disarm_header_timer()
        super().on_headers_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_header_timer()
        super().connection_lost(exc)


def server_config(
    app: ASGIApp, settings: GatewaySettings, host: str = "127.0.0.1", port: int = 8000
) -> uvicorn.Config:
    """uvicorn settings of the gateway: `header_timeout_s`, idle keep-alive connections
    closed after `KEEP_ALIVE_S`, WebSocket pings every `ws_ping_s`."""

    class GatewayHTTP(HeaderTimeout):
        header_timeout_s = settings.header_timeout_s

    return uvicorn.Config(
        app,
        host=host,
        port=port,
        http=GatewayHTTP,
        timeout_keep_alive=KEEP_ALIVE_S,
        ws_ping_interval=settings.ws_ping_s,
        log_level="warning",
        log_config=None,  # uvicorn's lines go through the process's logging (JSON lines)
    )
