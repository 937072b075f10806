"""``/v1/jobs``: submit, list, inspect, cancel jobs; metrics and artifacts."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import FileResponse
from pydantic import JsonValue

from api.deps import JobServiceDep
from api.routes.responses import (
    CONFLICT,
    INVALID,
    NOT_FOUND,
    QUEUE_FULL,
    TOO_LARGE,
    Responses,
)
from api.schemas import ArtifactList, ArtifactOut, JobOut, JobPage, JobRequest
from wmds_service.jobs import JobStatus

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])

IDEMPOTENCY_KEY_PATTERN = r"^[\x21-\x7e]{1,255}$"
CURSOR_PATTERN = r"^[1-9][0-9]{0,17}$"

MEDIA_TYPES = {
    ".mcap": "application/octet-stream",
    ".json": "application/json",
    ".png": "image/png",
    ".svg": "image/svg+xml",
    ".pdf": "application/pdf",
    ".csv": "text/csv",
    ".html": "text/html",
    ".txt": "text/plain",
}
_DOWNLOAD: Responses = {
    200: {
        "description": "The file",
        "content": {media: {} for media in sorted(set(MEDIA_TYPES.values()))},
    }
}


def media_type(name: str) -> str:
    """Content type of an artifact by its extension."""
    dot = name.rfind(".")
    return MEDIA_TYPES.get(name[dot:].lower() if dot >= 0 else "", "application/octet-stream")


@router.post(
    "",
    status_code=201,
    responses={**CONFLICT, **TOO_LARGE, **INVALID, **QUEUE_FULL},
)
async def submit_job(
    body: JobRequest,
    service: JobServiceDep,
    response: Response,
    idempotency_key: Annotated[
        str | None,
        Header(
            alias="Idempotency-Key",
            pattern=IDEMPOTENCY_KEY_PATTERN,
            description="Same key and body return the same job; same key, other body: 409.",
        ),
    ] = None,
) -> JobOut:
    """Queue a simulation job."""
    job, created = await service.submit(body.to_spec(), idempotency_key)
    response.headers["Location"] = f"/v1/jobs/{job.id}"
    if not created:
        response.headers["Idempotent-Replayed"] = "true"
    return JobOut.from_job(job)


@router.get("", responses=INVALID)
async def list_jobs(
    service: JobServiceDep,
    status: Annotated[JobStatus | None, Query(description="Only jobs in this status.")] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    cursor: Annotated[str | None, Query(pattern=CURSOR_PATTERN)] = None,
) -> JobPage:
    """Jobs, newest first, one page at a time."""
    jobs, next_cursor = service.page(
        status=status, limit=limit, cursor=None if cursor is None else int(cursor)
    )
    return JobPage(
        items=[JobOut.from_job(job) for job in jobs],
        next_cursor=None if next_cursor is None else str(next_cursor),
    )


@router.get("/{job_id}", responses=NOT_FOUND)
async def get_job(job_id: str, service: JobServiceDep) -> JobOut:
    """One job."""
    return JobOut.from_job(service.get(job_id))


@router.delete("/{job_id}", responses={**NOT_FOUND, **CONFLICT})
async def cancel_job(job_id: str, service: JobServiceDep) -> JobOut:
    """Cancel a queued or running job (its worker is killed); 409 once it has finished."""
    return JobOut.from_job(service.cancel(job_id))


@router.get("/{job_id}/metrics", responses={**NOT_FOUND, **CONFLICT})
async def get_metrics(job_id: str, service: JobServiceDep) -> dict[str, JsonValue]:
    """The run's ``metrics.json``; 409 until the job succeeded."""
    return service.metrics(job_id)


@router.get("/{job_id}/artifacts", responses=NOT_FOUND)
async def list_artifacts(job_id: str, service: JobServiceDep) -> ArtifactList:
    """Names, sizes and sha256 of the job's files."""
    infos = service.artifacts(job_id)
    return ArtifactList(job_id=job_id, artifacts=[ArtifactOut.from_info(i) for i in infos])


@router.get(
    "/{job_id}/artifacts/{name:path}",
    response_class=FileResponse,
    responses={**_DOWNLOAD, **NOT_FOUND},
)
async def download_artifact(job_id: str, name: str, service: JobServiceDep) -> FileResponse:
    """One artifact (``run.mcap``, ``metrics.json``, plots); ``ETag`` is its sha256."""
    path, info = service.artifact(job_id, name)
    return FileResponse(
        path,
        media_type=media_type(name),
        filename=path.name,
        headers={"ETag": f'"{info.sha256}"'},
    )
