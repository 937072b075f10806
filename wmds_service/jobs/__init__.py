"""Simulation jobs: persistent store, one worker process per job, live frame streams."""

from wmds_service.jobs.errors import (
    DataDirLocked,
    IdempotencyConflict,
    JobNotFound,
    JobServiceError,
    JobStateConflict,
    QueueFull,
)
from wmds_service.jobs.models import ArtifactInfo, Job, JobSpec, JobStatus
from wmds_service.jobs.service import JobService, MessageStream, ServiceConfig

__all__ = [
    "ArtifactInfo",
    "DataDirLocked",
    "IdempotencyConflict",
    "Job",
    "JobNotFound",
    "JobService",
    "JobServiceError",
    "JobSpec",
    "JobStateConflict",
    "JobStatus",
    "MessageStream",
    "QueueFull",
    "ServiceConfig",
]
