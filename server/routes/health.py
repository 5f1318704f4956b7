"""GET /healthz (the process is up) and GET /readyz (store and zenoh usable, and a live worker
of every kind a reach needs: 503 naming the kinds missing otherwise); no key."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from server.deps import GatewayDep
from server.fleet import NEEDED
from server.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz() -> Health:
    return Health(status="ok")


@router.get("/readyz", response_model=Health, responses={503: {"model": Health}})
async def readyz(gw: GatewayDep) -> JSONResponse:
    checks = {"store": True, "zenoh": not gw.fleet.session.is_closed()}
    try:
        gw.store.page(0, 1)
    except Exception:  # any store failure means not ready
        checks["store"] = False
    missing = gw.fleet.missing()
    for kind in NEEDED:
        checks[f"workers.{kind}"] = kind not in missing
    ok = checks["store"] and checks["zenoh"] and not missing
    body = Health(status="ok" if ok else "not_ready", checks=checks, missing=missing)
    return JSONResponse(body.model_dump(), status_code=200 if ok else 503)
