"""``WS /internal/v1/jobs/{id}/worker``: where a Dask worker reports the job it runs.

Not part of the public API (not in the OpenAPI document, not behind the API key): the worker
authenticates with the per-job token the API gave its task (``Authorization: Bearer``), valid
for that one job while it is handed to the cluster. See :mod:`wmds_service.jobs.dask_backend`.
"""

from __future__ import annotations

from fastapi import APIRouter, WebSocket
from starlette.websockets import WebSocketDisconnect

from api.deps import JobServiceDep
from api.streaming import CLOSE_NOT_FOUND

router = APIRouter(include_in_schema=False)


class _Connection:
    """The starlette WebSocket as a :class:`wmds_service.jobs.dask_backend.WorkerConnection`."""

    def __init__(self, websocket: WebSocket) -> None:
        self._ws = websocket
        self._closed = False

    async def receive(self) -> bytes | None:
        if self._closed:
            return None
        try:
            message = await self._ws.receive()
        except (WebSocketDisconnect, RuntimeError):
            self._closed = True
            return None
        if message["type"] == "websocket.disconnect":
            self._closed = True
            return None
        data = message.get("bytes")
        if data is None:  # text frames carry nothing here
            return b""
        return bytes(data)

    async def send(self, data: bytes) -> None:
        await self._ws.send_bytes(data)

    async def close(self, code: int, reason: str) -> None:
        if not self._closed:
            self._closed = True
            try:
                await self._ws.close(code, reason=reason[:120])
            except (WebSocketDisconnect, RuntimeError, OSError):
                pass


def _bearer(websocket: WebSocket) -> str | None:
    scheme, _, token = websocket.headers.get("authorization", "").partition(" ")
    return token if scheme.lower() == "bearer" and token else None


@router.websocket("/internal/v1/jobs/{job_id}/worker")
async def worker_channel(websocket: WebSocket, job_id: str, service: JobServiceDep) -> None:
    """One Dask worker's connection for one job (frames, artifacts, outcome; cancel back)."""
    await websocket.accept()
    conn = _Connection(websocket)
    served = False
    try:
        served = await service.serve_worker(job_id, _bearer(websocket), conn)
    finally:
        if served:
            await conn.close(1000, "done")
        else:
            await conn.close(CLOSE_NOT_FOUND, "this server does not run jobs on Dask")
