"""The job service: what the API calls. One object owns the store, executor and streams."""

from __future__ import annotations

import asyncio
import dataclasses
import fcntl
import functools
import json
import math
import os
from collections.abc import AsyncIterator, Awaitable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol

from wmds_service import runner
from wmds_service.errors import InputError
from wmds_service.jobs.errors import DataDirLocked, JobNotFound, JobStateConflict
from wmds_service.jobs.executor import JobExecutor
from wmds_service.jobs.models import ArtifactInfo, Job, JobSpec, JobStatus
from wmds_service.jobs.store import JobStore
from wmds_service.jobs.streams import Message, StreamHub, Subscriber, replay
from wmds_service.jobs.worker import PART_SUFFIX, STREAM_FILE
from wmds_service.uploads import (
    MAX_UNZIPPED_BYTES,
    MAX_UPLOAD_BYTES,
    UploadNotFound,
    UploadStore,
)

if TYPE_CHECKING:
    from wmds_service.jobs.dask_backend import DaskJobExecutor, WorkerConnection


class MessageStream(Protocol):
    """Stream messages (dicts) in order; ``aclose`` releases the stream early."""

    def __aiter__(self) -> AsyncIterator[Message]: ...

    def __anext__(self) -> Awaitable[Message]: ...

    def aclose(self) -> Awaitable[None]: ...


class LiveStream:
    """A subscriber of a running job's frames; ``aclose`` detaches it.

    Parameters
    ----------
    hub : StreamHub
    job_id : str
    subscriber : Subscriber
        Already attached to the hub.
    """

    def __init__(self, hub: StreamHub, job_id: str, subscriber: Subscriber) -> None:
        self._hub = hub
        self._job_id = job_id
        self.subscriber = subscriber

    def __aiter__(self) -> LiveStream:
        return self

    def __anext__(self) -> Awaitable[Message]:
        return self.subscriber.__anext__()

    async def aclose(self) -> None:
        self._hub.unsubscribe(self._job_id, self.subscriber)


@dataclass(frozen=True, slots=True, kw_only=True)
class ServiceConfig:
    """How the job service runs.

    Parameters
    ----------
    data_dir : Path
        Job store (``jobs.sqlite3``) and per-job folders (``jobs/<id>/``).
    max_workers : int
        Jobs running at the same time (one worker process each).
    job_timeout_s : float
        Wall time limit per job, s.
    max_queued : int
        Submissions are refused while this many jobs wait.
    stream_queue_size : int
        Frames buffered per stream subscriber before the oldest are dropped.
    sample_every : int
        Simulation steps between streamed frames.
    dask_scheduler : str, optional
        ``tcp://HOST:PORT``: run jobs as tasks of that Dask cluster
        (:mod:`wmds_service.jobs.dask_backend`) instead of local worker processes.
    dask_callback_url : str, optional
        ``http://HOST:PORT`` at which the Dask workers reach this API (required with
        ``dask_scheduler``).
    live_channels : bool
        Workers also send every streamed step's ``run.mcap`` channels to the hub's channel
        listeners (``hub.add_channel_listener``; the Foxglove server).
    max_upload_bytes : int
        Size limit of one upload (``data_dir/uploads``, :mod:`wmds_service.uploads`).
    max_unzipped_bytes : int
        Most bytes a scenario zip may unpack to.
    """

    data_dir: Path
    max_workers: int
    job_timeout_s: float = 1800.0
    max_queued: int = 1000
    stream_queue_size: int = 1024
    sample_every: int = 20
    dask_scheduler: str | None = None
    dask_callback_url: str | None = None
    live_channels: bool = False
    max_upload_bytes: int = MAX_UPLOAD_BYTES
    max_unzipped_bytes: int = MAX_UNZIPPED_BYTES


def _finite_or_none(value: Any) -> Any:
    """Replace NaN/Infinity (not JSON) with None, recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def end_message(job: Job) -> Message:
    """The last stream message of a job: status, error and headline metrics."""
    return {
        "type": "end",
        "job_id": job.id,
        "status": job.status.value,
        "error": job.error,
        "metrics": dict(job.summary) if job.summary is not None else None,
    }


class JobService:
    """Submit, inspect, cancel and stream simulation jobs.

    Call :meth:`start` on the event loop that serves requests and :meth:`stop` when done.

    Parameters
    ----------
    config : ServiceConfig
    """

    def __init__(self, config: ServiceConfig) -> None:
        self.config = config
        self.data_dir = config.data_dir
        self._lock_file: IO[str] | None = None
        self.store: JobStore | None = None
        self.hub = StreamHub(config.stream_queue_size)
        self.executor: JobExecutor | DaskJobExecutor | None = None
        self.uploads = UploadStore(config.data_dir / "uploads", config.max_upload_bytes,
                                   max_unzipped_bytes=config.max_unzipped_bytes)

    # -- life cycle ------------------------------------------------------------------------

    async def start(self) -> None:
        """Lock the data dir, open the store, recover from a previous run, start workers.

        Raises
        ------
        DataDirLocked
            Another server uses the data directory.
        """
        self.data_dir.mkdir(parents=True, exist_ok=True)
        lock_file = (self.data_dir / "server.lock").open("w")
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock_file.close()
            raise DataDirLocked(f"{self.data_dir} is in use by another server") from None
        lock_file.write(f"{os.getpid()}\n")
        lock_file.flush()
        self._lock_file = lock_file
        self.store = JobStore(self.data_dir / "jobs.sqlite3")
        if self.config.dask_scheduler is not None:
            await self._start_dask()
            return
        self.executor = JobExecutor(
            self.store,
            self.hub,
            self.data_dir / "jobs",
            end_message,
            max_workers=self.config.max_workers,
            job_timeout_s=self.config.job_timeout_s,
            sample_every=self.config.sample_every,
            live_channels=self.config.live_channels,
        )
        await self.executor.start()

    async def _start_dask(self) -> None:
        from wmds_service.jobs.dask_backend import DaskJobExecutor

        assert self.store is not None and self.config.dask_scheduler is not None
        if not self.config.dask_callback_url:
            raise ValueError("dask_callback_url is required with dask_scheduler")
        executor = DaskJobExecutor(
            self.store,
            self.hub,
            self.data_dir / "jobs",
            end_message,
            scheduler=self.config.dask_scheduler,
            callback_url=self.config.dask_callback_url,
            max_workers=self.config.max_workers,
            job_timeout_s=self.config.job_timeout_s,
            sample_every=self.config.sample_every,
        )
        await executor.start()
        self.executor = executor

    async def serve_worker(self, job_id: str, token: str | None, conn: WorkerConnection) -> bool:
        """Hand a Dask worker's connection to the executor; False without a Dask executor."""
        executor = self.executor
        if executor is None or not hasattr(executor, "serve_worker"):
            return False
        await executor.serve_worker(job_id, token, conn)
        return True

    async def stop(self) -> None:
        """Kill running workers (their jobs fail), close the store, release the data dir."""
        if self.executor is not None:
            await self.executor.stop()
            self.executor = None
        if self.store is not None:
            self.store.close()
            self.store = None
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def _store(self) -> JobStore:
        if self.store is None:
            raise RuntimeError("job service is not started")
        return self.store

    def _executor(self) -> JobExecutor | DaskJobExecutor:
        if self.executor is None:
            raise RuntimeError("job service is not started")
        return self.executor

    # -- jobs ------------------------------------------------------------------------------

    async def submit(self, spec: JobSpec, idempotency_key: str | None = None) -> tuple[Job, bool]:
        """Validate and queue a job.

        Parameters
        ----------
        spec : JobSpec
        idempotency_key : str, optional
            A repeat with the same key and spec returns the first job.

        Returns
        -------
        job : Job
        created : bool
            False when the key returned an earlier job.

        Raises
        ------
        wmds_service.errors.InputError
            Unknown scenario, setup or parameter, or a value out of range.
        IdempotencyConflict
            The key was used with another spec.
        QueueFull
            Too many jobs wait.
        """
        # a tire uploaded by the client is a file of the upload store: its path is allowed
        # (any other tire.file must be a shipped name)
        tire_uploaded = "tire" in (spec.upload or {})
        spec = self._resolve_tire(spec)
        if spec.upload is not None:
            await asyncio.to_thread(functools.partial(
                runner.validate_upload_job, dict(spec.upload or {}), self.uploads,
                spec.setup, spec.duration_s, dict(spec.params),
                allow_tire_paths=tire_uploaded))
        else:
            await asyncio.to_thread(functools.partial(
                runner.validate_job, spec.scenario, spec.setup, spec.duration_s,
                dict(spec.params), allow_tire_paths=tire_uploaded))
        job, created = self._store().create(
            spec, idempotency_key=idempotency_key, max_queued=self.config.max_queued
        )
        if created:
            self._executor().notify()
        return job, created

    def _resolve_tire(self, spec: JobSpec) -> JobSpec:
        """An upload job's ``upload.tire`` (a ``.tir`` upload id) becomes its ``tire.file``
        parameter: the stored file's path (issue #17 reads it)."""
        upload = dict(spec.upload or {})
        tire = upload.pop("tire", None)
        if tire is None:
            return spec
        try:
            path = self.uploads.tire(str(tire))
        except UploadNotFound as exc:
            raise InputError("tire.upload", str(exc)) from None
        return dataclasses.replace(spec, params={**spec.params, "tire.file": str(path)},
                                   upload=upload or None)

    def get(self, job_id: str) -> Job:
        """The job, or :class:`JobNotFound`."""
        job = self._store().get(job_id)
        if job is None:
            raise JobNotFound(f"no job {job_id!r}")
        return job

    def page(
        self, *, status: JobStatus | None = None, limit: int = 50, cursor: int | None = None
    ) -> tuple[list[Job], int | None]:
        """One page of jobs, newest first, and the cursor of the next page (None at the end)."""
        return self._store().page(status=status, limit=limit, before=cursor)

    def cancel(self, job_id: str) -> Job:
        """Cancel a queued or running job.

        Raises
        ------
        JobNotFound
        JobStateConflict
            The job already finished.
        """
        job = self.get(job_id)
        cancelled = self._executor().cancel(job)
        if cancelled is None:
            job = self.get(job_id)
            raise JobStateConflict(f"job {job_id} already {job.status.value}", job.status.value)
        return cancelled

    # -- results ---------------------------------------------------------------------------

    def metrics(self, job_id: str) -> dict[str, Any]:
        """The run's ``metrics.json`` (NaN and infinities as null).

        Raises
        ------
        JobNotFound
        JobStateConflict
            The job has not succeeded.
        """
        job = self.get(job_id)
        if job.status is not JobStatus.SUCCEEDED:
            raise JobStateConflict(
                f"job {job_id} is {job.status.value}; metrics exist once it succeeded",
                job.status.value,
            )
        path, _ = self.artifact(job_id, "metrics.json")
        data = json.loads(path.read_text())
        return _finite_or_none(data) if isinstance(data, dict) else {"metrics": data}

    def artifacts(self, job_id: str) -> list[ArtifactInfo]:
        """Names, sizes and sha256 of a job's artifacts (empty until it succeeded)."""
        self.get(job_id)
        return self._store().artifacts(job_id)

    def artifact(self, job_id: str, name: str) -> tuple[Path, ArtifactInfo]:
        """Path and record of one artifact; only recorded names resolve (no path tricks).

        Raises
        ------
        JobNotFound
            No such job or artifact.
        """
        for info in self.artifacts(job_id):
            if info.name == name:
                path = self._executor().job_dir(job_id) / "artifacts" / name
                if path.is_file():
                    return path, info
        raise JobNotFound(f"job {job_id} has no artifact {name!r}")

    # -- streams ---------------------------------------------------------------------------

    def stream(self, job_id: str, rate_hz: float) -> tuple[MessageStream, bool]:
        """Frames of a job: live from now on if it has not finished, else the recorded run.

        A live stream is attached before this returns, so no frame or end message between
        the call and the first read is lost.

        Parameters
        ----------
        job_id : str
        rate_hz : float
            Frames per simulated second; 0 for all frames (replay: as fast as read).

        Returns
        -------
        messages : MessageStream
            Frame messages, then one ``end`` message. Call ``aclose()`` when leaving early.
        live : bool
            False for a replay.

        Raises
        ------
        JobNotFound
        """
        job = self.get(job_id)
        if job.status.is_terminal:
            job_dir = self._executor().job_dir(job_id)
            path = job_dir / STREAM_FILE
            if not path.exists():
                path = job_dir / (STREAM_FILE + PART_SUFFIX)
            return replay(path, rate_hz, end_message(job)), False
        return LiveStream(self.hub, job_id, self.hub.subscribe(job_id, rate_hz)), True

    # -- health ----------------------------------------------------------------------------

    def health(self) -> dict[str, int]:
        """Jobs running, worker slots and jobs queued."""
        executor = self._executor()
        return {
            "running": executor.running_count,
            "max_workers": executor.max_workers,
            "queued": self._store().count(JobStatus.QUEUED),
        }
