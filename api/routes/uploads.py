"""``/v1/uploads``: trajectory files, zipped SUMO scenarios and ``.tir`` tire files.

Stored by content (:mod:`wmds_service.uploads`); a job then references an upload by id
(``POST /v1/jobs`` with ``trajectory``, ``sumo`` or ``tire``). ``POST
/v1/uploads/{id}/maneuvers`` runs the maneuver mining of a SUMO upload as a job.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, HTTPException, Response, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field, JsonValue

from api.deps import JobServiceDep
from api.routes.responses import INVALID, NOT_FOUND, QUEUE_FULL, TOO_LARGE
from api.schemas import JobOut
from wmds_service.jobs import JobSpec
from wmds_service.uploads import UploadNotFound, UploadTooLarge

router = APIRouter(prefix="/v1/uploads", tags=["uploads"])

UPLOAD_ID_PATTERN = r"^[0-9a-f]{64}$"


class UploadOut(BaseModel):
    """A stored upload: its id (sha256 of the bytes), kind, and what was found in it
    (trajectory: ``form``, ``duration_s``, ``samples``; SUMO zip: ``configs``; tire:
    ``fittyp``, ``version``). ``created`` is false when the same bytes were stored before."""

    model_config = ConfigDict(extra="allow")

    id: str
    kind: str
    filename: str
    size_bytes: int
    created: bool = False


class ManeuversRequest(BaseModel):
    """``POST /v1/uploads/{id}/maneuvers`` body."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    config: str = Field(min_length=1, max_length=255, description="A .sumocfg of the zip.")


def _not_found(exc: UploadNotFound) -> HTTPException:
    return HTTPException(404, detail=str(exc))


@router.post("", status_code=201, responses={**TOO_LARGE, **INVALID})
async def create_upload(
    file: Annotated[UploadFile, File(description="CSV/MCAP trajectory, SUMO zip or .tir")],
    service: JobServiceDep,
    response: Response,
) -> UploadOut:
    """Store an upload (content-addressed, deduplicated); 413 over the size limit, 422 with
    the member and the rule for a zip that breaks one."""
    store = service.uploads

    def put() -> tuple[dict[str, JsonValue], bool]:
        up, created = store.put(file.filename or "", file.file)
        return up.to_dict(), created

    try:
        body, created = await run_in_threadpool(put)
    except UploadTooLarge as exc:
        raise HTTPException(413, detail=str(exc)) from None
    finally:
        await file.close()
    response.headers["Location"] = f"/v1/uploads/{body['id']}"
    response.status_code = 201 if created else 200
    return UploadOut(**body, created=created)  # type: ignore[arg-type]


@router.get("/{upload_id}", responses=NOT_FOUND)
async def get_upload(upload_id: str, service: JobServiceDep) -> UploadOut:
    """What an upload holds."""
    try:
        return UploadOut(**service.uploads.get(upload_id).to_dict())  # type: ignore[arg-type]
    except UploadNotFound as exc:
        raise _not_found(exc) from None


@router.post("/{upload_id}/maneuvers", status_code=201,
             responses={**NOT_FOUND, **INVALID, **QUEUE_FULL})
async def mine_upload(upload_id: str, body: ManeuversRequest, service: JobServiceDep,
                      response: Response) -> JobOut:
    """Run the maneuver mining of a SUMO upload as a job: artifacts ``maneuvers.json`` (the
    rows of ``wmds sumo-maneuvers --json``) and ``metrics.json`` (counts by kind)."""
    try:
        service.uploads.get(upload_id)
    except UploadNotFound as exc:
        raise _not_found(exc) from None
    spec = JobSpec(scenario=f"upload:maneuvers:{upload_id}", setup="mining",
                   upload={"kind": "maneuvers", "id": upload_id, "config": body.config})
    job, _created = await service.submit(spec)
    response.headers["Location"] = f"/v1/jobs/{job.id}"
    return JobOut.from_job(job)
