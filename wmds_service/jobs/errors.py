"""Errors of the job service; the API maps each to one HTTP status."""

from __future__ import annotations


class JobServiceError(Exception):
    """Base class: ``str(error)`` is a message fit for the client."""


class JobNotFound(JobServiceError):
    """No job (or no such artifact of a job) with that id."""


class JobStateConflict(JobServiceError):
    """The job is not in a state that allows the request (cancel a finished job, metrics of a
    running one). ``status`` is the job's current status."""

    def __init__(self, message: str, status: str) -> None:
        super().__init__(message)
        self.status = status


class IdempotencyConflict(JobServiceError):
    """An ``Idempotency-Key`` was reused with a different request body."""

    def __init__(self, message: str, job_id: str) -> None:
        super().__init__(message)
        self.job_id = job_id


class QueueFull(JobServiceError):
    """Too many jobs waiting; try again later."""


class DataDirLocked(JobServiceError):
    """Another server already serves this data directory."""
