"""What the local executor (:class:`wmds_service.jobs.executor.JobExecutor`) and the Dask
executor (:class:`wmds_service.jobs.dask_backend.DaskJobExecutor`) share: a dispatcher task
woken by :meth:`JobDispatcher.notify`, the per-job folders, failing the jobs a previous server
left running, finishing a job (running -> final, stream sealed and ended) and cancelling one.
Each subclass says how a job starts (:meth:`JobDispatcher._fill_slots`) and how a running one
is stopped (:meth:`JobDispatcher._kill_running`)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from wmds_service.jobs.models import ArtifactInfo, Job, JobStatus
from wmds_service.jobs.store import JobStore
from wmds_service.jobs.streams import StreamHub
from wmds_service.jobs.worker import PART_SUFFIX, STREAM_FILE

log = logging.getLogger(__name__)

RESTARTED = "server restarted during run"
STOPPED = "server stopped during run"

EndMessage = Callable[[Job], dict[str, object]]


class JobDispatcher:
    """The shared part of both executors (module docstring).

    Parameters
    ----------
    store : JobStore
    hub : StreamHub
        Where frames of running jobs go.
    jobs_dir : Path
        Parent of the per-job folders (on the API's disk).
    end_message : callable
        Builds the stream's end message from a finished job.
    max_workers : int
        Jobs running (or handed to the cluster) at the same time.
    job_timeout_s : float
        Wall time limit per job, s.
    sample_every : int
        Simulation steps between frames.
    """

    def __init__(self, store: JobStore, hub: StreamHub, jobs_dir: Path,
                 end_message: EndMessage, *, max_workers: int, job_timeout_s: float,
                 sample_every: int = 20) -> None:
        if max_workers < 1:
            raise ValueError("max_workers must be at least 1")
        self.store = store
        self.hub = hub
        self.jobs_dir = jobs_dir
        self.max_workers = max_workers
        self.job_timeout_s = job_timeout_s
        self.sample_every = sample_every
        self._end_message = end_message
        self._wake: asyncio.Event | None = None
        self._dispatcher: asyncio.Task[None] | None = None

    # -- hooks -----------------------------------------------------------------------------

    def _fill_slots(self) -> None:
        """Start queued jobs while there are free slots."""
        raise NotImplementedError

    def _kill_running(self, job_id: str) -> None:
        """Stop the worker of a job that was just cancelled (if it has one)."""
        raise NotImplementedError

    # -- dispatch --------------------------------------------------------------------------

    def notify(self) -> None:
        """Wake the dispatcher: a job was queued or a slot freed."""
        if self._wake is not None:
            self._wake.set()

    def job_dir(self, job_id: str) -> Path:
        """The folder of one job (on the API's disk)."""
        return self.jobs_dir / job_id

    def _start_dispatching(self, name: str) -> None:
        self._wake = asyncio.Event()
        self._dispatcher = asyncio.create_task(self._dispatch(), name=name)
        self.notify()

    async def _stop_dispatching(self) -> None:
        if self._dispatcher is not None:
            self._dispatcher.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._dispatcher
            self._dispatcher = None

    async def _dispatch(self) -> None:
        assert self._wake is not None
        while True:
            await self._wake.wait()
            self._wake.clear()
            try:
                self._fill_slots()
            except Exception:
                log.exception("dispatching queued jobs failed (%s)", type(self).__name__)

    # -- outcomes --------------------------------------------------------------------------

    def _fail_left_running(self, before: Callable[[Job], None] | None = None) -> list[Job]:
        """Fail the jobs a previous server left running (``before`` sees each first)."""
        failed = []
        for job in self.store.with_status(JobStatus.RUNNING):
            if before is not None:
                before(job)
            self._seal_stream(job.id)
            updated = self.store.transition(job.id, JobStatus.RUNNING, JobStatus.FAILED,
                                            error=RESTARTED)
            if updated is not None:
                failed.append(updated)
        return failed

    def _finish(self, job_id: str, status: JobStatus, *, error: str | None = None,
                summary: Mapping[str, float] | None = None,
                artifacts: Sequence[ArtifactInfo] = ()) -> None:
        """Running -> ``status`` if still running (a cancel may have won), then end streams."""
        self._seal_stream(job_id)
        job = self.store.transition(job_id, JobStatus.RUNNING, status, error=error,
                                    summary=summary, artifacts=artifacts)
        if job is not None:
            self.hub.close(job_id, self._end_message(job))

    def _seal_stream(self, job_id: str) -> None:
        """Give a killed worker's partial frame recording its final name, for replay."""
        part = self.job_dir(job_id) / (STREAM_FILE + PART_SUFFIX)
        with contextlib.suppress(FileNotFoundError):
            os.replace(part, self.job_dir(job_id) / STREAM_FILE)

    def cancel(self, job: Job) -> Job | None:
        """Cancel a queued or running job.

        Parameters
        ----------
        job : Job
            The job as last read.

        Returns
        -------
        Job or None
            The cancelled job, or None if it reached a final state first.
        """
        for _ in range(3):
            if job.status.is_terminal:
                return None
            updated = self.store.transition(job.id, job.status, JobStatus.CANCELLED)
            if updated is not None:
                self._kill_running(job.id)
                self.hub.close(job.id, self._end_message(updated))
                return updated
            fresh = self.store.get(job.id)
            if fresh is None:
                return None
            job = fresh
        return None
