"""``GET /healthz``: liveness and worker slots, never behind the API key."""

from __future__ import annotations

from importlib import metadata

from fastapi import APIRouter

from api.deps import JobServiceDep, SettingsDep
from api.schemas import Health

router = APIRouter(tags=["health"])


def _version() -> str:
    try:
        return metadata.version("wmds")
    except metadata.PackageNotFoundError:
        return "0+unknown"


VERSION = _version()


@router.get("/healthz")
async def healthz(service: JobServiceDep, settings: SettingsDep) -> Health:
    """The server is up; jobs running, worker slots, queue length, whether a key is needed."""
    return Health.from_counts(VERSION, service.health(), settings.auth_enabled)
