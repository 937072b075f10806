"""``WS /v1/jobs/{id}/stream``: live frames of a job, or the recorded run once it finished."""

from __future__ import annotations

from fastapi import APIRouter, WebSocket

from api.deps import JobServiceDep, SettingsDep, key_matches
from api.streaming import CLOSE_BAD_QUERY, CLOSE_NOT_FOUND, CLOSE_POLICY, StreamQuery, pump
from wmds_service.jobs import JobNotFound

router = APIRouter(tags=["jobs"])


def _bearer(websocket: WebSocket) -> str | None:
    scheme, _, token = websocket.headers.get("authorization", "").partition(" ")
    return token if scheme.lower() == "bearer" and token else None


@router.websocket("/v1/jobs/{job_id}/stream")
async def stream_job(
    websocket: WebSocket, job_id: str, service: JobServiceDep, settings: SettingsDep
) -> None:
    """Frames (``seq``, ``t``, reference and simulated accelerations, pose, tilt, ``dropped``)
    at ``rate_hz``, then an ``end`` message; ``?token=`` when the server has an API key."""
    await websocket.accept()
    query = StreamQuery.parse(dict(websocket.query_params))
    token = websocket.query_params.get("token") or _bearer(websocket)
    if not key_matches(settings, token):
        await websocket.close(CLOSE_POLICY, reason="missing or wrong token")
        return
    if isinstance(query, str):
        await websocket.close(CLOSE_BAD_QUERY, reason=query)
        return
    try:
        messages, _live = service.stream(job_id, query.rate_hz)
    except JobNotFound as error:
        await websocket.close(CLOSE_NOT_FOUND, reason=str(error)[:120])
        return
    await pump(websocket, messages, query.format)
