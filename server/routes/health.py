"""GET /healthz (the process is up) and GET /readyz (store and zenoh usable); no key."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from server.deps import GatewayDep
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
    for kind in ("perception", "planning", "control", "arm"):
        checks[f"workers.{kind}"] = bool(gw.fleet.live(kind)[kind])
    ok = checks["store"] and checks["zenoh"]
    body = Health(status="ok" if ok else "not_ready", checks=checks)
    return JSONResponse(body.model_dump(), status_code=200 if ok else 503)
