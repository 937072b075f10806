"""Error responses: every error body is JSON and names what went wrong.

FastAPI's default 422 handler echoes the rejected input, and a NaN in it makes the response
itself fail to serialise (a 500). Here the input is never echoed; each error carries
``loc``, ``field`` (dotted, without ``body``), ``msg``, ``type`` and, for names, ``choices``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException
from starlette.routing import Match

from api.schemas import ErrorDetail, ErrorResponse, ValidationErrorResponse
from wmds_service.errors import InputError
from wmds_service.jobs import (
    IdempotencyConflict,
    JobNotFound,
    JobStateConflict,
    QueueFull,
)

# request parts whose name is not part of the field path
_LOCATIONS = ("body", "query", "path", "header", "cookie")


def field_name(loc: Sequence[object]) -> str:
    """Dotted field name of a pydantic ``loc`` (``("body", "params", "a.b")`` -> ``params.a.b``)."""
    parts = [str(p) for p in loc if p != "[key]"]
    if parts and parts[0] in _LOCATIONS and len(parts) > 1:
        parts = parts[1:]
    return ".".join(parts)


def _json_safe_loc(loc: Sequence[object]) -> list[str | int]:
    return [p if isinstance(p, int) and not isinstance(p, bool) else str(p) for p in loc]


def validation_details(
    errors: Sequence[Mapping[str, object]], choices: Mapping[str, Sequence[str]]
) -> list[ErrorDetail]:
    """Turn pydantic errors into response details; ``choices`` lists valid names by field."""
    details = []
    for error in errors:
        loc = error.get("loc", ())
        assert isinstance(loc, Sequence)
        field = field_name(loc)
        details.append(
            ErrorDetail(
                loc=_json_safe_loc(loc),
                field=field,
                msg=str(error.get("msg", "invalid value")),
                type=str(error.get("type", "value_error")),
                choices=list(choices[field]) if field in choices else None,
            )
        )
    return details


def _respond(
    status: int, body: ErrorResponse | ValidationErrorResponse, **headers: str
) -> JSONResponse:
    return JSONResponse(
        body.model_dump(mode="json", exclude_none=True), status_code=status, headers=headers
    )


async def _request_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    choices = getattr(request.app.state, "choices", {})
    return _respond(422, ValidationErrorResponse(detail=validation_details(exc.errors(), choices)))


async def _input_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, InputError)
    detail = ErrorDetail(
        loc=["body", *exc.field.split(".", 1)],
        field=exc.field,
        msg=exc.message,
        type="invalid_input",
        choices=list(exc.choices) or None,
    )
    return _respond(422, ValidationErrorResponse(detail=[detail]))


async def _not_found(request: Request, exc: Exception) -> JSONResponse:
    return _respond(404, ErrorResponse(detail=str(exc)))


async def _state_conflict(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, JobStateConflict)
    return _respond(409, ErrorResponse(detail=str(exc), status=exc.status))


async def _idempotency_conflict(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, IdempotencyConflict)
    return _respond(409, ErrorResponse(detail=str(exc), job_id=exc.job_id))


async def _queue_full(request: Request, exc: Exception) -> JSONResponse:
    return _respond(429, ErrorResponse(detail=str(exc)), **{"Retry-After": "10"})


def allowed_methods(request: Request) -> list[str]:
    """Methods of every route whose path matches the request (for ``Allow``).

    Starlette fills ``Allow`` from the first route with a matching path only, which is wrong
    when GET and DELETE of one path are separate routes.
    """
    methods: set[str] = set()
    for route in request.app.router.routes:
        route_methods = getattr(route, "methods", None)
        if route_methods and route.matches(request.scope)[0] in (Match.FULL, Match.PARTIAL):
            methods |= set(route_methods)
    return sorted(methods)


async def _http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    if exc.status_code == 400:
        # FastAPI's answer to a body it cannot decode (not UTF-8): bad input is a 422 here
        detail = ErrorDetail(
            loc=["body"], field="body", msg="body is not valid JSON", type="json_invalid"
        )
        return _respond(422, ValidationErrorResponse(detail=[detail]))
    headers = dict(exc.headers or {})
    if exc.status_code == 405:
        headers["Allow"] = ", ".join(allowed_methods(request))
    return JSONResponse({"detail": exc.detail}, status_code=exc.status_code, headers=headers)


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers above on ``app``."""
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _request_validation)
    app.add_exception_handler(InputError, _input_error)
    app.add_exception_handler(JobNotFound, _not_found)
    app.add_exception_handler(JobStateConflict, _state_conflict)
    app.add_exception_handler(IdempotencyConflict, _idempotency_conflict)
    app.add_exception_handler(QueueFull, _queue_full)
