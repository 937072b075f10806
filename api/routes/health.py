"""``GET /healthz``: liveness and worker slots, never behind the API key."""

from __future__ import annotations

from importlib import metadata

from fastapi import APIRouter

from api.deps import JobServiceDep
from api.schemas import Health

router = APIRouter(tags=["health"])


def _version() -> str:
    try:
        return metadata.version("wmds")
    except metadata.PackageNotFoundError:
        return "0+unknown"


VERSION = _version()


@router.get("/healthz")
async def healthz(service: JobServiceDep) -> Health:
    """The server is up; jobs running, worker slots and queue length."""
    return Health.from_counts(VERSION, service.health())
