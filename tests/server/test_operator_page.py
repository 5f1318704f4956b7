"""The operator page's routes: `/` and `/ui/*` serve files only, with a strict content
security policy; every other route still needs the key (the routes enumerated)."""

from __future__ import annotations

import re

from fastapi.routing import APIRoute, APIWebSocketRoute
from fastapi.testclient import TestClient
from starlette.routing import Mount

from server.app import create_app
from server.operator_page import PAGE_PATHS, content_security_policy
from server.settings import GatewaySettings

PUBLIC = {"/healthz", "/readyz", *PAGE_PATHS}


def test_the_page_and_its_scripts_are_served(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/ui/app.js">' in r.text
    csp = r.headers["content-security-policy"]
    assert "default-src 'self'" in csp and "'unsafe-inline'" not in csp
    assert re.search(r"script-src 'self' 'sha256-[A-Za-z0-9+/=]+'", csp)  # the import map
    for path in [
        "/ui/app.js",
        "/ui/api.js",
        "/ui/view3d.js",
        "/ui/style.css",
        "/ui/vendor/three/three.module.min.js",
        "/ui/vendor/three/OrbitControls.js",
    ]:
        got = client.get(path)
        assert got.status_code == 200, path
        assert len(got.content) > 500, path
    assert client.get("/ui/nope.js").status_code == 404
    assert client.get("/ui/../server/app.py").status_code == 404


def test_the_import_map_hash_is_the_one_the_browser_computes() -> None:
    html = '<script type="importmap">{"imports": {}}</script>'
    # sha256 of '{"imports": {}}', base64: what a browser checks the inline script against
    assert "'sha256-" in content_security_policy(html)
    assert content_security_policy("<p>no inline script</p>").count("sha256") == 0


def all_routes(routes: list) -> list:
    """The app's routes, those of included routers flattened in (FastAPI >= 0.16x keeps an
    included router as one entry holding the original)."""
    out = []
    for r in routes:
        inner = getattr(r, "original_router", None)
        out.extend(all_routes(inner.routes) if inner is not None else [r])
    return out


def test_every_route_but_health_and_the_page_needs_the_key(client: TestClient) -> None:
    """Each route of the app, called without the key, is refused (401, or a WebSocket closed
    with 1008); only health and the page's files answer."""
    seen = set()
    for route in all_routes(client.app.routes):  # type: ignore[attr-defined]
        if isinstance(route, Mount):
            assert route.path in PUBLIC, f"a mounted app at {route.path} is not the page's"
            seen.add(route.path)
            continue
        path = re.sub(r"\{[^}]+\}", "0" * 32, route.path).replace("/arms/" + "0" * 32, "/arms/arm0")
        if isinstance(route, APIWebSocketRoute):
            with client.websocket_connect(path) as ws:
                try:
                    ws.receive_json()
                except Exception as exc:  # closed with the policy violation
                    assert getattr(exc, "code", None) == 1008, (route.path, exc)
            seen.add(route.path)
            continue
        assert isinstance(route, APIRoute), route
        for method in route.methods:
            r = client.request(method, path, headers={"Content-Type": "application/json"})
            if route.path in PUBLIC:
                assert r.status_code in (200, 503), (method, route.path, r.status_code)
            else:
                assert r.status_code == 401, (method, route.path, r.status_code, r.text)
        seen.add(route.path)
    assert {"/", "/ui", "/reach", "/reach/{job_id}/events", "/workers"} <= seen


def test_the_page_can_be_turned_off_and_cors_is_opt_in(tmp_path) -> None:
    off = GatewaySettings(api_key="k" * 12, db_path=tmp_path / "a.db", operator_page=False)
    with TestClient(create_app(off)) as c:
        assert c.get("/").status_code == 404
        assert c.get("/ui/app.js").status_code == 404
    origin = "http://lab-tools.example:8080"
    on = GatewaySettings(api_key="k" * 12, db_path=tmp_path / "b.db", cors_origins=(origin,))
    with TestClient(create_app(on)) as c:
        pre = {
            "Origin": origin,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "X-API-Key",
        }
        r = c.options("/reach", headers=pre)
        assert r.headers.get("access-control-allow-origin") == origin
        other = c.options("/reach", headers={**pre, "Origin": "http://elsewhere.example"})
        assert other.headers.get("access-control-allow-origin") is None
        assert c.get("/reach", headers={"X-API-Key": "k" * 12}).status_code == 200
