"""Request dependencies: the job service, the settings, the API key check."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.requests import HTTPConnection

from api.settings import Settings
from wmds_service.jobs import JobService

_bearer = HTTPBearer(auto_error=False, description="The server's WMDS_API_KEY.")


def get_settings(conn: HTTPConnection) -> Settings:
    """The app's settings."""
    settings: Settings = conn.app.state.settings
    return settings


def get_job_service(conn: HTTPConnection) -> JobService:
    """The app's job service (started by the lifespan)."""
    service: JobService = conn.app.state.job_service
    return service


SettingsDep = Annotated[Settings, Depends(get_settings)]
JobServiceDep = Annotated[JobService, Depends(get_job_service)]


def key_matches(settings: Settings, presented: str | None) -> bool:
    """Constant-time comparison of a presented token with the API key (True without a key)."""
    if settings.api_key is None:
        return True
    if presented is None:
        return False
    expected = settings.api_key.get_secret_value().encode()
    return hmac.compare_digest(presented.encode(), expected)


def require_api_key(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """401 unless ``Authorization: Bearer <WMDS_API_KEY>`` is sent."""
    token = None if credentials is None else credentials.credentials
    if not key_matches(settings, token):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail="missing or wrong API key",
            headers={"WWW-Authenticate": "Bearer"},
        )
