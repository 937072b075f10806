"""Documented error responses shared by the routes (so the OpenAPI schema lists them)."""

from __future__ import annotations

from typing import Any

from api.schemas import ErrorResponse, ValidationErrorResponse

Responses = dict[int | str, dict[str, Any]]

UNAUTHORIZED: Responses = {401: {"model": ErrorResponse, "description": "Missing or wrong API key"}}
NOT_FOUND: Responses = {404: {"model": ErrorResponse, "description": "No such job or artifact"}}
CONFLICT: Responses = {409: {"model": ErrorResponse, "description": "Job state does not allow it"}}
INVALID: Responses = {422: {"model": ValidationErrorResponse, "description": "Invalid request"}}
TOO_LARGE: Responses = {413: {"model": ErrorResponse, "description": "Request body too large"}}
QUEUE_FULL: Responses = {429: {"model": ErrorResponse, "description": "Too many queued jobs"}}
