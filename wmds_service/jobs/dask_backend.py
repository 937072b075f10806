"""Job executor on a Dask cluster (``WMDS_DASK_SCHEDULER``): the API side of a remote job.

Each queued job becomes one Dask task (:func:`wmds_service.scaleout.remote_job.run_remote_job`)
with a fresh per-job token. The worker shares no file system with the API: it connects back to
the API's internal WebSocket (:meth:`DaskJobExecutor.serve_worker`, routed by
``api.routes.internal``), and frames, artifacts and the outcome come over that one connection.
The API records the frames for replay and writes the artifacts into the job's folder itself,
checking each one's size and sha256 on arrival, so the service looks the same to a client as
with local worker processes.

Faults:

* the worker process dies (segfault, ``os._exit``, OOM kill): its connection drops without a
  ``done``; the job fails with a message naming the worker, and its Dask task is cancelled.
  The nanny restarts the worker; other jobs are not touched;
* the scheduler re-runs the task of a dead worker elsewhere: the second connection finds the
  job already claimed (or finished) and is refused (close 4409), so no job runs twice;
* the task cannot reach the API or raises before it connects: the Dask future's exception
  fails the job (queued -> failed) with that message;
* cancel: the API sends ``cancel``; the run stops at its next frame. If the connection is still
  open after :data:`KILL_GRACE_S` (the run is stuck in compiled code), the worker is restarted
  through its nanny;
* the time limit: as cancel, with a ``failed`` status and the limit in the message;
* the API restarts: running jobs fail as with local workers (their tokens die with the API, so
  a late connection of an old task is refused); queued jobs are submitted again.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
import os
import secrets
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Protocol

import msgpack  # type: ignore[import-untyped]

from wmds_service.jobs.dispatch import STOPPED, EndMessage, JobDispatcher
from wmds_service.jobs.models import ArtifactInfo, Job, JobStatus
from wmds_service.jobs.store import JobStore
from wmds_service.jobs.streams import StreamHub
from wmds_service.jobs.worker import PART_SUFFIX, STREAM_FILE
from wmds_service.scaleout.remote_job import CLOSE_ALREADY_CLAIMED, run_remote_job, upload_files
from wmds_service.uploads import UploadNotFound, UploadStore

log = logging.getLogger(__name__)

CLOSE_POLICY = 1008
HELLO_TIMEOUT_S = 30.0
KILL_GRACE_S = 5.0
CONNECT_TIMEOUT_S = 15.0


class WorkerConnection(Protocol):
    """One worker's WebSocket as the API route hands it over."""

    async def receive(self) -> bytes | None:
        """The next binary message; None once the connection closed."""
        ...

    async def send(self, data: bytes) -> None: ...

    async def close(self, code: int, reason: str) -> None: ...


@dataclass(slots=True)
class _Remote:
    """One job handed to the cluster."""

    job_id: str
    token: str
    future: Any = None
    claimed: bool = False
    worker: str | None = None
    conn: WorkerConnection | None = None
    finished: asyncio.Event = field(default_factory=asyncio.Event)
    send_lock: asyncio.Lock = field(default_factory=asyncio.Lock)


def _pack(message: Mapping[str, Any]) -> bytes:
    return msgpack.packb(message, use_bin_type=True)


class _ArtifactWriter:
    """Receives one artifact's chunks into ``<name>.part``, checks size and sha256, renames."""

    def __init__(self, artifact_dir: Path, header: Mapping[str, Any]) -> None:
        name = str(header.get("name", ""))
        rel = Path(name)
        if not name or rel.is_absolute() or ".." in rel.parts:
            raise ValueError(f"artifact name {name!r} is not a relative path")
        self.info = ArtifactInfo(name=rel.as_posix(), size_bytes=int(header["size_bytes"]),
                                 sha256=str(header["sha256"]))
        self.target = artifact_dir / rel
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.part = self.target.with_name(self.target.name + PART_SUFFIX)
        self._file: IO[bytes] = self.part.open("wb")
        self._digest = hashlib.sha256()
        self._size = 0

    def write(self, data: bytes) -> None:
        self._digest.update(data)
        self._size += len(data)
        if self._size > self.info.size_bytes:
            raise ValueError(f"artifact {self.info.name}: more than the announced "
                             f"{self.info.size_bytes} bytes")
        self._file.write(data)

    def finish(self) -> ArtifactInfo:
        self._file.close()
        if self._size != self.info.size_bytes or self._digest.hexdigest() != self.info.sha256:
            self.part.unlink(missing_ok=True)
            raise ValueError(f"artifact {self.info.name}: received {self._size} bytes with "
                             f"sha256 {self._digest.hexdigest()}, announced "
                             f"{self.info.size_bytes} bytes with sha256 {self.info.sha256}")
        os.replace(self.part, self.target)
        return self.info

    def abort(self) -> None:
        self._file.close()
        self.part.unlink(missing_ok=True)


class DaskJobExecutor(JobDispatcher):
    """Runs queued jobs as tasks of a Dask cluster; same interface as
    :class:`wmds_service.jobs.executor.JobExecutor` plus :meth:`serve_worker`.

    Parameters
    ----------
    store, hub, jobs_dir, end_message
        As for the local executor.
    scheduler : str
        ``tcp://HOST:PORT`` of the Dask scheduler.
    callback_url : str
        ``http://HOST:PORT`` at which the workers reach this API.
    max_workers : int
        Jobs handed to the cluster at a time (set it to the cluster's thread count or more).
    job_timeout_s : float
        Wall time limit per job from the moment a worker starts it, s.
    sample_every : int
        Simulation steps between frames.
    """

    def __init__(self, store: JobStore, hub: StreamHub, jobs_dir: Path,
                 end_message: EndMessage, *, scheduler: str, callback_url: str,
                 max_workers: int, job_timeout_s: float, sample_every: int = 20) -> None:
        super().__init__(store, hub, jobs_dir, end_message, max_workers=max_workers,
                         job_timeout_s=job_timeout_s, sample_every=sample_every)
        self.scheduler = scheduler
        self.callback_url = callback_url.rstrip("/")
        self._remote: dict[str, _Remote] = {}
        self._watchers: dict[str, asyncio.Task[None]] = {}
        self._client: Any = None

    # -- life cycle ------------------------------------------------------------------------

    async def start(self) -> None:
        """Connect to the scheduler, fail jobs a previous server left running, dispatch.

        Raises
        ------
        RuntimeError
            No scheduler answered within :data:`CONNECT_TIMEOUT_S` (or ``distributed`` is
            missing).
        """
        try:
            import distributed
        except ImportError as exc:
            raise RuntimeError("WMDS_DASK_SCHEDULER is set but Dask is not installed: "
                               "pip install 'wmds[dask]'") from exc
        try:
            self._client = await distributed.Client(self.scheduler, asynchronous=True,
                                                    timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise RuntimeError(f"WMDS_DASK_SCHEDULER={self.scheduler}: no Dask scheduler "
                               f"answered within {CONNECT_TIMEOUT_S:g} s: {exc}") from exc
        self.recover()
        self._start_dispatching("wmds-dask-dispatcher")

    def recover(self) -> list[Job]:
        """Fail the jobs a previous server left running (their workers report to nobody)."""
        return self._fail_left_running()

    async def stop(self) -> None:
        """Stop dispatching, cancel the cluster's tasks of this server, fail running jobs."""
        await self._stop_dispatching()
        for remote in list(self._remote.values()):
            self._finish(remote.job_id, JobStatus.FAILED, error=STOPPED)
            await self._kill(remote)
        watchers = list(self._watchers.values())
        for task in watchers:
            task.cancel()
        await asyncio.gather(*watchers, return_exceptions=True)
        if self._client is not None:
            with contextlib.suppress(Exception):
                await self._client.close()
            self._client = None

    @property
    def running_count(self) -> int:
        """Jobs a worker has started and not finished."""
        return sum(1 for r in self._remote.values() if r.claimed and not r.finished.is_set())

    # -- dispatch --------------------------------------------------------------------------

    def _fill_slots(self) -> None:
        if len(self._remote) >= self.max_workers:
            return
        for job in self.store.with_status(JobStatus.QUEUED):
            if len(self._remote) >= self.max_workers:
                return
            if job.id in self._remote:
                continue
            self._submit(job)

    def _submit(self, job: Job) -> None:
        remote = _Remote(job_id=job.id, token=secrets.token_urlsafe(32))
        job_dir = self.job_dir(job.id)
        job_dir.mkdir(parents=True, exist_ok=True)
        (job_dir / "job.json").write_text(json.dumps(
            {"id": job.id, "spec": job.spec.to_dict(), "sample_every": self.sample_every,
             "dask_scheduler": self.scheduler}, indent=2))
        try:
            files = upload_files(job.spec, UploadStore(self.jobs_dir.parent / "uploads"))
        except (OSError, UploadNotFound) as exc:  # the upload vanished since the submit
            failed = self.store.transition(job.id, JobStatus.QUEUED, JobStatus.FAILED,
                                           error=f"the job's upload is gone: {exc}")
            if failed is not None:
                self.hub.close(job.id, self._end_message(failed))
            return
        remote.future = self._client.submit(
            run_remote_job, job.id, job.spec.to_dict(), self.sample_every, self.callback_url,
            remote.token, files, key=f"wmds-job-{job.id}", pure=False, retries=0)
        self._remote[job.id] = remote
        self._watchers[job.id] = asyncio.create_task(self._watch(remote),
                                                     name=f"wmds-dask-job-{job.id}")

    async def _watch(self, remote: _Remote) -> None:
        """Wait for the task, then for the worker's connection; fail what nobody concluded."""
        job_id = remote.job_id
        try:
            error: str | None = None
            try:
                result = await remote.future
                if isinstance(result, dict) and result.get("status") == "refused":
                    log.info("job %s: a repeated task was refused: %s", job_id,
                             result.get("reason"))
            except asyncio.CancelledError:
                if asyncio.current_task() is not None and asyncio.current_task().cancelling():  # type: ignore[union-attr]
                    raise
                error = "the job's Dask task was cancelled"
            except Exception as exc:  # KilledWorker, a task that could not reach the API
                name = type(exc).__name__
                if name == "KilledWorker":
                    error = ("the Dask workers running this job died (a crash such as a "
                             f"segfault or os._exit, or the worker was killed): {exc}")
                elif name == "FutureCancelledError":
                    error = f"the job's Dask task was cancelled on the cluster: {exc}"
                else:
                    error = f"{exc}" if isinstance(exc, RuntimeError) else f"{name}: {exc}"
            if remote.claimed:
                await remote.finished.wait()
            current = self.store.get(job_id)
            if current is not None and not current.status.is_terminal:
                if error is None:
                    error = "the job's Dask task ended without reporting an outcome"
                if current.status is JobStatus.QUEUED:
                    updated = self.store.transition(job_id, JobStatus.QUEUED,
                                                    JobStatus.FAILED, error=error)
                    if updated is not None:
                        self.hub.close(job_id, self._end_message(updated))
                else:
                    self._finish(job_id, JobStatus.FAILED, error=error)
        finally:
            self._remote.pop(job_id, None)
            self._watchers.pop(job_id, None)
            with contextlib.suppress(Exception):
                remote.future.release()
            self.notify()

    async def _kill(self, remote: _Remote) -> None:
        """Cancel the job's task; a run that is under way stops at its next frame, or its
        worker is restarted by its nanny after :data:`KILL_GRACE_S`."""
        if remote.conn is not None and not remote.finished.is_set():
            with contextlib.suppress(Exception):
                async with remote.send_lock:
                    await remote.conn.send(_pack({"type": "cancel"}))
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(KILL_GRACE_S):
                    await remote.finished.wait()
            if not remote.finished.is_set() and remote.worker and self._client is not None:
                log.warning("job %s: restarting stuck worker %s", remote.job_id, remote.worker)
                with contextlib.suppress(Exception):
                    await self._client.restart_workers([remote.worker])
        if remote.future is not None and self._client is not None:
            with contextlib.suppress(Exception):
                await self._client.cancel([remote.future])

    # -- the worker's connection -----------------------------------------------------------

    async def serve_worker(self, job_id: str, token: str | None,
                           conn: WorkerConnection) -> None:
        """Talk to the worker that runs ``job_id``: claim, frames, artifacts, outcome."""
        remote = self._remote.get(job_id)
        if remote is None or token is None or not hmac.compare_digest(
                token.encode(), remote.token.encode()):
            await conn.close(CLOSE_POLICY, "unknown job or wrong token")
            return
        if remote.claimed:
            await conn.close(CLOSE_ALREADY_CLAIMED,
                             "job already started on a worker that died; not run twice")
            return
        remote.claimed = True  # before any await: a second connection is refused from now on
        try:
            await self._serve_claimed(remote, conn)
        finally:
            remote.conn = None
            remote.finished.set()

    async def _serve_claimed(self, remote: _Remote, conn: WorkerConnection) -> None:
        job_id = remote.job_id
        try:
            async with asyncio.timeout(HELLO_TIMEOUT_S):
                raw = await conn.receive()
            hello = msgpack.unpackb(raw, raw=False) if raw is not None else None
        except (TimeoutError, ValueError):
            hello = None
        if not isinstance(hello, dict) or hello.get("type") != "hello":
            await conn.close(CLOSE_POLICY, "expected a hello message")
            remote.claimed = False  # nothing ran: the task may try again
            return
        remote.worker = str(hello.get("worker") or "")
        where = f"{remote.worker} (host {hello.get('host')}, pid {hello.get('pid')})"
        started = self.store.transition(job_id, JobStatus.QUEUED, JobStatus.RUNNING)
        if started is None:
            await conn.close(CLOSE_ALREADY_CLAIMED, "job is no longer queued")
            return
        remote.conn = conn
        await conn.send(_pack({"type": "go"}))
        job_dir = self.job_dir(job_id)
        artifact_dir = job_dir / "artifacts"
        artifact_dir.mkdir(parents=True, exist_ok=True)
        frames = 0
        artifacts: list[ArtifactInfo] = []
        writer: _ArtifactWriter | None = None
        outcome: tuple[JobStatus, dict[str, Any]] | None = None
        unpacker = msgpack.Unpacker(raw=False)
        with (job_dir / (STREAM_FILE + PART_SUFFIX)).open("wb") as record:
            try:
                async with asyncio.timeout(self.job_timeout_s):
                    while outcome is None:
                        raw = await conn.receive()
                        if raw is None:
                            break
                        message = msgpack.unpackb(raw, raw=False)
                        kind = message.get("type") if isinstance(message, dict) else None
                        if kind == "frames":
                            data = bytes(message["data"])
                            record.write(data)
                            unpacker.feed(data)
                            for frame in unpacker:
                                frames += 1
                                self.hub.publish(job_id, frame)
                        elif kind == "artifact":
                            if writer is not None:
                                artifacts.append(writer.finish())
                            writer = _ArtifactWriter(artifact_dir, message)
                        elif kind == "data" and writer is not None:
                            writer.write(bytes(message["data"]))
                        elif kind == "done":
                            if writer is not None:
                                artifacts.append(writer.finish())
                                writer = None
                            summary = message.get("summary")
                            outcome = (JobStatus.SUCCEEDED, {
                                "summary": summary if isinstance(summary, dict) else {},
                                "artifacts": artifacts})
                        elif kind == "error":
                            outcome = (JobStatus.FAILED,
                                       {"error": str(message.get("message"))})
            except TimeoutError:
                outcome = (JobStatus.FAILED, {"error": f"job exceeded its time limit of "
                                                       f"{self.job_timeout_s:g} s"})
                self._spawn_kill(remote)
            except (ValueError, KeyError, TypeError) as exc:
                outcome = (JobStatus.FAILED, {"error": f"bad message from worker {where}: "
                                                       f"{exc}"})
                self._spawn_kill(remote)
            finally:
                if writer is not None:  # an artifact left half received
                    writer.abort()
        if outcome is None:
            current = self.store.get(job_id)
            if current is not None and current.status is JobStatus.RUNNING:
                log.warning("job %s: worker %s went away", job_id, where)
            outcome = (JobStatus.FAILED, {"error": (
                f"the Dask worker running this job died: {where} dropped its connection "
                f"after {frames} frames without a result (a crash such as a segfault or "
                "os._exit, or the worker was killed); the job is not retried")})
            if self._client is not None and remote.future is not None:
                with contextlib.suppress(Exception):
                    await self._client.cancel([remote.future])
        status, extra = outcome
        self._finish(job_id, status, **extra)
        if status is JobStatus.SUCCEEDED:
            with contextlib.suppress(Exception):
                async with remote.send_lock:
                    await conn.send(_pack({"type": "ack"}))

    def _spawn_kill(self, remote: _Remote) -> None:
        task = asyncio.get_running_loop().create_task(self._kill(remote))
        task.add_done_callback(lambda t: t.exception() if not t.cancelled() else None)

    # -- outcome and cancel ----------------------------------------------------------------

    def _kill_running(self, job_id: str) -> None:
        remote = self._remote.get(job_id)
        if remote is not None:
            self._spawn_kill(remote)
