"""/reach: submit, read, page, cancel, and the run's pictures."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Query, Response
from fastapi.exceptions import RequestValidationError

from server.deps import GatewayDep, job_view
from server.orchestrator import IdempotencyConflictError, MissingWorkersError, QueueFullError
from server.schemas import ErrorBody, FieldErrors, JobPage, JobState, ReachJob, ReachRequest
from workers.perception.detection.query import QueryError, UnknownWordsError

router = APIRouter(prefix="/reach", tags=["reach"])
JobId = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$", description="job id")]
ERRORS: dict[int | str, dict[str, Any]] = {401: {"model": ErrorBody}, 404: {"model": ErrorBody}}
RETRY_AFTER_S = 10
RETRY_AFTER = {
    "Retry-After": {
        "description": "seconds to wait before trying again",
        "schema": {"type": "integer"},
    }
}


@router.post(
    "",
    status_code=202,
    response_model=ReachJob,
    responses={
        200: {"model": ReachJob, "description": "the job of a known idempotency key"},
        400: {"model": ErrorBody, "description": "the body is not JSON"},
        409: {"model": ErrorBody},
        408: {"model": ErrorBody, "description": "the body did not arrive in time"},
        413: {"model": ErrorBody, "description": "the body is over the limit"},
        422: {
            "model": FieldErrors,
            "description": "the body is invalid, or the goal (loc body.goal) has a word the "
            "query reader does not know (named, with the nouns it knows) or names no object "
            "or colour: nothing is stored, the arm does not move",
        },
        429: {
            "model": ErrorBody,
            "description": "too many reaches wait for this arm",
            "headers": RETRY_AFTER,
        },
        503: {
            "model": ErrorBody,
            "description": "no live worker of a kind every reach needs (named)",
            "headers": RETRY_AFTER,
        },
        401: {"model": ErrorBody},
    },
)
async def submit(body: ReachRequest, gw: GatewayDep, response: Response) -> ReachJob:
    """Accept a reach; it runs in the background. Follow it at `url` or `events_url`. The goal
    is read first: one the perception worker could never find (a word it does not know) is
    refused at once with 422."""
    retry = {"Retry-After": str(RETRY_AFTER_S)}
    try:
        job, created = gw.manager.submit(body)
    except QueryError as exc:  # nothing stored, nothing moves
        kind = "unknown_words" if isinstance(exc, UnknownWordsError) else "unreadable_goal"
        raise RequestValidationError(
            [{"loc": ("body", "goal"), "msg": str(exc), "type": kind}]
        ) from None
    except IdempotencyConflictError as exc:
        raise HTTPException(409, str(exc)) from None
    except QueueFullError as exc:
        raise HTTPException(429, str(exc), headers=retry) from None
    except MissingWorkersError as exc:
        raise HTTPException(503, str(exc), headers=retry) from None
    if created:
        gw.metrics.submitted.inc()
    else:
        response.status_code = 200
    view = job_view(job)
    response.headers["Location"] = view.url
    return view


@router.get("", response_model=JobPage, responses={401: {"model": ErrorBody}})
async def page(
    gw: GatewayDep,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    state: JobState | None = None,
) -> JobPage:
    """Jobs, newest first."""
    jobs, total = gw.store.page(offset, limit, state)
    return JobPage(items=[job_view(j) for j in jobs], total=total, offset=offset, limit=limit)


@router.get("/{job_id}", response_model=ReachJob, responses=ERRORS)
async def get_job(job_id: JobId, gw: GatewayDep) -> ReachJob:
    job = gw.store.get(job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id}")
    return job_view(job)


@router.delete("/{job_id}", response_model=ReachJob, responses=ERRORS)
async def cancel(job_id: JobId, gw: GatewayDep) -> ReachJob:
    """Cancel a job: motion halts at the next control step; the job ends CANCELLED. A job
    already ended is returned as it is."""
    job = await gw.manager.cancel(job_id)
    if job is None:
        raise HTTPException(404, f"no job {job_id}")
    return job_view(job)


@router.get("/{job_id}/artifacts", response_model=list[str], responses=ERRORS)
async def artifacts(job_id: JobId, gw: GatewayDep) -> list[str]:
    """Names of the run's artifacts (tip-camera views, the path picture, scene3d.bin)."""
    if gw.store.get(job_id) is None:
        raise HTTPException(404, f"no job {job_id}")
    return gw.store.artifact_names(job_id)


@router.get(
    "/{job_id}/artifacts/{name}",
    responses={
        **ERRORS,
        200: {"content": {"image/png": {}, "application/octet-stream": {}}},
    },
    response_class=Response,
)
async def artifact(
    job_id: JobId,
    name: Annotated[str, Path(pattern=r"^[A-Za-z0-9_\-]{1,64}\.(png|bin)$")],
    gw: GatewayDep,
) -> Response:
    """One artifact: a PNG picture, or `scene3d.bin`, the job's 3-D view (its layout:
    `server.orchestrator.scene3d`)."""
    got = gw.store.artifact(job_id, name)
    if got is None:
        raise HTTPException(404, f"no artifact {name} for job {job_id}")
    return Response(got[1], media_type=got[0])
