"""The FastAPI application factory."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import Depends, FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse

from api.deps import require_api_key
from api.errors import install_error_handlers
from api.foxglove_live import SUBPROTOCOL, FoxgloveLive
from api.middleware import BodySizeLimit
from api.routes import catalog, dashboard, health, internal, jobs, stream, uploads
from api.routes.health import VERSION
from api.routes.responses import UNAUTHORIZED
from api.settings import Settings
from wmds_service.jobs import JobService, ServiceConfig

log = logging.getLogger("uvicorn.error")

DESCRIPTION = """Simulation jobs for the Wheeled Mobile Driving Simulator: submit a scenario with
a control setup, follow it live over `WS /v1/jobs/{id}/stream?rate_hz=50&format=json|msgpack`,
then fetch its metrics and artifacts (`run.mcap`, plots)."""


def service_config(settings: Settings) -> ServiceConfig:
    """The job service part of the settings."""
    return ServiceConfig(
        data_dir=settings.data_dir,
        max_workers=settings.max_workers,
        job_timeout_s=settings.job_timeout_s,
        max_queued=settings.max_queued,
        stream_queue_size=settings.stream_queue_size,
        sample_every=settings.sample_every,
        dask_scheduler=settings.dask_scheduler,
        dask_callback_url=settings.callback_url if settings.dask_scheduler else None,
        live_channels=settings.foxglove_port is not None,
        max_upload_bytes=settings.max_upload_bytes,
        max_unzipped_bytes=settings.max_unzipped_bytes,
    )


def _with_catalog_enums(
    schema: dict[str, Any], choices: dict[str, list[str]], parameter_keys: list[str]
) -> dict[str, Any]:
    """Declare the valid scenario and setup names and parameter keys in the job request."""
    properties = (
        schema.get("components", {}).get("schemas", {}).get("JobRequest", {}).get("properties", {})
    )
    for field, names in choices.items():
        if field in properties and names:
            properties[field]["enum"] = list(names)
    params = properties.get("params")
    if params is not None and parameter_keys:
        params["propertyNames"] = {"enum": list(parameter_keys)}
    return schema


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app: routes, error handlers, body limit, API key, job service lifespan.

    Parameters
    ----------
    settings : Settings, optional
        Defaults to ``Settings()`` (environment).

    Returns
    -------
    FastAPI
        Start it with a lifespan-aware server (uvicorn, or ``TestClient`` as a context
        manager): the lifespan opens the job store and starts the workers.
    """
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        service = JobService(service_config(settings))
        await service.start()
        app.state.job_service = service
        app.state.foxglove = None
        try:
            if settings.foxglove_port is not None:
                key = None if settings.api_key is None else settings.api_key.get_secret_value()
                live = FoxgloveLive(settings.host, settings.foxglove_port, key)
                await live.start()
                service.hub.add_channel_listener(live)
                app.state.foxglove = live
                log.info("Foxglove live on ws://%s:%d (%s)", settings.host, live.port, SUBPROTOCOL)
            yield
        finally:
            await service.stop()
            if app.state.foxglove is not None:
                await app.state.foxglove.stop()

    app = FastAPI(
        title="WMDS simulation service",
        version=VERSION,
        description=DESCRIPTION,
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        openapi_url=None,
    )
    app.state.settings = settings
    app.state.choices = catalog.catalog_choices()
    install_error_handlers(app)
    # uploads have their own limit (plus room for the multipart framing); the store checks
    # the file's own size exactly
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes,
                       path_limits={"/v1/uploads": settings.max_upload_bytes + 64 * 1024})

    guarded = [Depends(require_api_key)] if settings.auth_enabled else []
    guarded_responses = UNAUTHORIZED if settings.auth_enabled else {}
    app.include_router(health.router)
    for router in (catalog.router, jobs.router, uploads.router):
        app.include_router(router, dependencies=guarded, responses=guarded_responses)
    app.include_router(stream.router)
    app.include_router(internal.router)  # Dask workers report here (per-job token)
    app.include_router(dashboard.router)

    def openapi_schema() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = _with_catalog_enums(
                app.openapi(), app.state.choices, catalog.parameter_keys()
            )
        return app.openapi_schema

    @app.get("/openapi.json", include_in_schema=False, dependencies=guarded)
    async def openapi_json() -> JSONResponse:
        return JSONResponse(openapi_schema())

    @app.get("/docs", include_in_schema=False, dependencies=guarded)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title=app.title)

    return app
