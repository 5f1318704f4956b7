"""POST /arms/{id}/stop and GET /workers."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path

from server.deps import GatewayDep
from server.fleet import NEEDED
from server.schemas import ARM_ID, ErrorBody, StopReply, WorkersReply

router = APIRouter(tags=["arms"])


@router.post(
    "/arms/{arm_id}/stop",
    response_model=StopReply,
    responses={
        401: {"model": ErrorBody},
        404: {"model": ErrorBody, "description": "no live arm node and no reach has that arm"},
    },
)
async def stop_arm(arm_id: Annotated[str, Path(pattern=ARM_ID)], gw: GatewayDep) -> StopReply:
    """Halt the arm at its next control step; the reach running on it ends CANCELLED."""
    if not gw.fleet.is_live("arm", arm_id) and arm_id not in gw.manager.running():
        raise HTTPException(404, f"no arm {arm_id!r}: no live arm node has that id")
    return await gw.manager.stop_arm(arm_id)


@router.get("/workers", response_model=WorkersReply, responses={401: {"model": ErrorBody}})
async def workers(gw: GatewayDep) -> WorkersReply:
    """Live workers by kind, from their zenoh liveliness tokens."""
    live = gw.fleet.live()
    for kind in NEEDED:
        live.setdefault(kind, [])
    return WorkersReply(workers=live)
