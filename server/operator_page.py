"""The operator's page: `GET /` (its HTML) and `/ui/*` (its scripts, styles and the vendored
three.js), static files from `clients/web/static`. They hold no job, arm or worker data: the
page reads all of that from the keyed API with the key the operator types in, so the page
adds no route that bypasses the key (tests/server/test_operator_page.py enumerates them)."""

from __future__ import annotations

import base64
import hashlib
import re

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from clients.web import STATIC

PAGE_PATHS = ("/", "/ui")  # the page's public routes (files only)
_INLINE = re.compile(r"<script type=\"importmap\">(.*?)</script>", re.S)


def content_security_policy(html: str) -> str:
    """Scripts, styles and connections from this origin only; the page's inline import map
    allowed by its hash; images from blob: URLs (the artifacts the page fetched with the key)."""
    hashes = " ".join(
        f"'sha256-{base64.b64encode(hashlib.sha256(m.encode()).digest()).decode()}'"
        for m in _INLINE.findall(html)
    )
    return (
        "default-src 'self'; "
        f"script-src 'self' {hashes}; "
        "style-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
        "frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
    )


def mount_operator_page(app: FastAPI) -> None:
    """Add the page's two routes to `app`."""
    html = (STATIC / "index.html").read_text(encoding="utf-8")
    headers = {
        "Content-Security-Policy": content_security_policy(html),
        "X-Content-Type-Options": "nosniff",
        "Referrer-Policy": "no-referrer",
        "Cache-Control": "no-cache",
    }

    @app.get("/", include_in_schema=False, response_class=HTMLResponse)
    async def operator_page() -> HTMLResponse:
        """The operator's page (sign in with the API key, then submit, watch, stop)."""
        return HTMLResponse(html, headers=headers)

    app.mount("/ui", StaticFiles(directory=STATIC), name="ui")
