"""Job executor: at most N worker processes at a time, one per job, the rest queued.

Each job runs in a process of its own, in its own session (process group), so a crash, a
hang past the time limit or a cancel kills that job's processes and nothing else. The
process is forked from the warm fork server (:mod:`wmds_service.processes.warm`, the one
the sweep uses: the stack imported, the kernels loaded), entry
:func:`wmds_service.jobs.worker.warm_main`; on a platform without a fork server it is a
fresh ``python -m wmds_service.jobs.worker``.
The executor runs on the server's event loop; the store's compare-and-set decides every race
(a cancel against the worker finishing, the dispatcher against a cancel of a queued job).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import logging
import multiprocessing.connection
import multiprocessing.process
import os
import signal
from collections.abc import Mapping
from pathlib import Path

import msgpack  # type: ignore[import-untyped]

from wmds_service.jobs.dispatch import STOPPED, EndMessage, JobDispatcher
from wmds_service.jobs.models import ArtifactInfo, Job, JobStatus
from wmds_service.jobs.store import JobStore
from wmds_service.jobs.streams import StreamHub
from wmds_service.jobs.worker import (
    PARENT_PID_ENV,
    WORKER_MODULE,
    warm_main,
)
from wmds_service.processes import start_python
from wmds_service.processes.warm import ensure_fork_server, has_fork_server, warm_context

log = logging.getLogger(__name__)




def kill_group(pid: int) -> None:
    """SIGKILL the process group led by ``pid`` (a worker and anything it started)."""
    for kill in (os.killpg, os.kill):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            kill(pid, signal.SIGKILL)


WARM_SERVER_MARK = b"multiprocessing.forkserver"  # in the command line of a warm worker


def is_worker_of(pid: int, job_id: str) -> bool:
    """Whether ``pid`` is a live worker process of ``job_id`` (so a reused pid is left alone):
    ``python -m wmds_service.jobs.worker JOB_ID ...``, or a fork of the warm server working
    in the job's folder (its name is the job id)."""
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    if state == "Z":
        return False
    cmdline = raw.split(b"\0")
    if WORKER_MODULE.encode() in cmdline and job_id.encode() in cmdline:
        return True
    if WARM_SERVER_MARK in raw:
        try:
            return Path(os.readlink(f"/proc/{pid}/cwd")).name == job_id
        except OSError:
            return False
    return False


class _ServerEnds:
    """The server's ends of a warm worker's pipes, closed like a stdin pipe when the job is
    over: the lifeline, and the transport that reads the frames pipe.

    The transport must be closed explicitly: uvloop (uvicorn's loop) keeps a read pipe
    registered until its transport is closed, and once the pipe's file was closed behind its
    back (the job killed before its end of file, the file object collected) the next pipe
    that gets the same fd number fails to connect with ``[Errno 17] File exists``."""

    def __init__(self, conn: multiprocessing.connection.Connection,
                 frames: asyncio.BaseTransport) -> None:
        self._conn = conn
        self._frames = frames

    def close(self) -> None:
        self._conn.close()
        self._frames.close()  # closes the pipe's file too


class WarmProcess:
    """A job process forked from the warm server, with the part of the interface of
    :class:`asyncio.subprocess.Process` the executor uses (``pid``, ``stdout``, ``stdin``,
    ``wait``, ``returncode``)."""

    def __init__(self, proc: multiprocessing.process.BaseProcess, stdout: asyncio.StreamReader,
                 ends: _ServerEnds) -> None:
        assert proc.pid is not None
        self._proc = proc
        self.pid: int = proc.pid
        self.stdout = stdout
        self.stdin = ends
        self._exited: asyncio.Future[None] | None = None

    @classmethod
    async def start(cls, job_id: str, job_dir: Path) -> WarmProcess:
        """Fork the job's process from the warm server (started on first use)."""
        ctx = warm_context()
        frames_r, frames_w = ctx.Pipe(duplex=False)
        life_r, life_w = ctx.Pipe(duplex=False)
        proc = ctx.Process(  # type: ignore[attr-defined]  # not in BaseContext's stubs
            target=warm_main, args=(job_id, str(job_dir), frames_w, life_r),
            name=f"wmds-job-{job_id}", daemon=True)
        # the fork happens in a thread (it waits for the fork server); a cancel meanwhile
        # lets the start finish and kills what it started
        started = asyncio.ensure_future(asyncio.to_thread(proc.start))
        try:
            await asyncio.shield(started)
        except BaseException:
            with contextlib.suppress(Exception):
                await started
            if proc.pid is not None:
                kill_group(proc.pid)
            for conn in (frames_r, life_w):
                conn.close()
            raise
        finally:
            frames_w.close()
            life_r.close()
        loop = asyncio.get_running_loop()
        reader = asyncio.StreamReader()
        pipe = os.fdopen(os.dup(frames_r.fileno()), "rb", buffering=0)
        frames_r.close()
        transport, _ = await loop.connect_read_pipe(
            lambda: asyncio.StreamReaderProtocol(reader), pipe)
        return cls(proc, reader, _ServerEnds(life_w, transport))

    @property
    def returncode(self) -> int | None:
        """Exit status (negative: killed by that signal), None while running."""
        return self._proc.exitcode

    async def wait(self) -> int | None:
        """Wait for the process to end; its exit status."""
        if self._proc.exitcode is not None:
            return self._proc.exitcode
        loop = asyncio.get_running_loop()
        if self._exited is None:
            fut: asyncio.Future[None] = loop.create_future()
            sentinel = self._proc.sentinel

            def ready() -> None:
                loop.remove_reader(sentinel)
                if not fut.done():
                    fut.set_result(None)

            loop.add_reader(sentinel, ready)
            self._exited = fut
        await asyncio.shield(self._exited)
        self._proc.join()  # the status is there: returns at once
        return self._proc.exitcode


def _describe_exit(returncode: int | None) -> str:
    if returncode is None:
        return "worker process ended"
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"worker process was killed by {name}"
    return f"worker process exited with status {returncode}"


def _log_tail(path: Path, limit: int = 400) -> str:
    try:
        with path.open("rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - limit))
            text = f.read().decode(errors="replace")
    except OSError:
        return ""
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1].strip() if lines else ""


class JobExecutor(JobDispatcher):
    """Runs queued jobs in worker processes.

    Parameters
    ----------
    store : JobStore
        The job store.
    hub : StreamHub
        Where frames of running jobs go.
    jobs_dir : Path
        Parent of the per-job folders.
    end_message : callable
        Builds the stream's end message from a finished job.
    max_workers : int
        Jobs running at the same time.
    job_timeout_s : float
        Wall time limit per job, s.
    sample_every : int
        Simulation steps between frames.
    live_channels : bool
        Workers also send the ``run.mcap`` channels of each streamed step (to the hub's
        channel listeners: the Foxglove server).
    """

    def __init__(
        self,
        store: JobStore,
        hub: StreamHub,
        jobs_dir: Path,
        end_message: EndMessage,
        *,
        max_workers: int,
        job_timeout_s: float,
        sample_every: int = 20,
        live_channels: bool = False,
    ) -> None:
        super().__init__(store, hub, jobs_dir, end_message, max_workers=max_workers,
                         job_timeout_s=job_timeout_s, sample_every=sample_every)
        self.live_channels = live_channels
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._procs: dict[str, asyncio.subprocess.Process | WarmProcess] = {}

    # -- life cycle ------------------------------------------------------------------------

    async def start(self) -> None:
        """Reconcile the store with reality, then start dispatching queued jobs."""
        self.recover()
        await asyncio.to_thread(ensure_fork_server)  # warms up while the first jobs queue
        self._start_dispatching("wmds-dispatcher")

    def recover(self) -> list[Job]:
        """Fail jobs left running by a previous server and kill their leftover workers."""

        def kill_leftover(job: Job) -> None:
            if job.pid is not None and is_worker_of(job.pid, job.id):
                log.warning("killing leftover worker %d of job %s", job.pid, job.id)
                kill_group(job.pid)

        return self._fail_left_running(kill_leftover)

    async def stop(self) -> None:
        """Stop dispatching, kill running workers, mark their jobs failed."""
        await self._stop_dispatching()
        tasks = list(self._tasks.values())
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    @property
    def running_count(self) -> int:
        """Jobs with a worker slot."""
        return len(self._tasks)

    # -- dispatch --------------------------------------------------------------------------

    def _fill_slots(self) -> None:
        while len(self._tasks) < self.max_workers:
            job = self.store.next_queued()
            if job is None:
                return
            started = self.store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING)
            if started is None:
                continue  # cancelled meanwhile
            task = asyncio.create_task(self._run(started), name=f"wmds-job-{job.id}")
            self._tasks[job.id] = task
            task.add_done_callback(functools.partial(self._slot_freed, job.id))

    def _slot_freed(self, job_id: str, _task: asyncio.Task[None]) -> None:
        self._tasks.pop(job_id, None)
        self.notify()

    # -- one job ---------------------------------------------------------------------------

    async def _run(self, job: Job) -> None:
        job_dir = self.job_dir(job.id)
        proc: asyncio.subprocess.Process | WarmProcess
        try:
            job_dir.mkdir(parents=True, exist_ok=True)
            config = {"id": job.id, "spec": job.spec.to_dict(), "sample_every": self.sample_every,
                      "live_channels": self.live_channels,
                      "uploads_dir": str(self.jobs_dir.parent / "uploads")}
            (job_dir / "job.json").write_text(json.dumps(config, indent=2))
            if has_fork_server():
                proc = await WarmProcess.start(job.id, job_dir)
            else:
                proc = await self._start_cold(job.id, job_dir)
        except Exception as error:  # noqa: BLE001 - the job fails with the reason
            self._finish(job.id, JobStatus.FAILED, error=f"could not start worker: {error}")
            return
        self._procs[job.id] = proc
        self.store.set_pid(job.id, proc.pid)
        current = self.store.get(job.id)
        if current is None or current.status is not JobStatus.RUNNING:
            kill_group(proc.pid)  # cancelled while the process was starting
        try:
            async with asyncio.timeout(self.job_timeout_s):
                final = await self._pump(job.id, proc)
                await proc.wait()
        except TimeoutError:
            kill_group(proc.pid)
            await proc.wait()
            self._finish(
                job.id,
                JobStatus.FAILED,
                error=f"job exceeded its time limit of {self.job_timeout_s:g} s",
            )
            return
        except asyncio.CancelledError:
            kill_group(proc.pid)
            with contextlib.suppress(ProcessLookupError):
                await asyncio.shield(proc.wait())
            self._finish(job.id, JobStatus.FAILED, error=STOPPED)
            raise
        finally:
            kill_group(proc.pid)  # anything the worker left behind in its group
            self._procs.pop(job.id, None)
            if proc.stdin is not None:
                proc.stdin.close()
        self._conclude(job.id, final, proc.returncode, job_dir)

    async def _start_cold(self, job_id: str, job_dir: Path) -> asyncio.subprocess.Process:
        """A fresh ``python -m wmds_service.jobs.worker`` (no fork server on this platform)."""
        with (job_dir / "worker.log").open("ab") as log_file:
            # the child imports wmds_service from this tree (installed or not), with
            # unbuffered output; PARENT_PID_ENV lets it notice a dead server
            return await start_python(
                ["-m", WORKER_MODULE, job_id, str(job_dir)],
                env_extra={PARENT_PID_ENV: str(os.getpid())},
                stdin=asyncio.subprocess.PIPE,
                stdout=asyncio.subprocess.PIPE,
                stderr=log_file,
                start_new_session=True,
            )

    async def _pump(
        self, job_id: str, proc: asyncio.subprocess.Process | WarmProcess
    ) -> Mapping[str, object] | None:
        """Forward frames to the hub until the worker closes its pipe; return its last word."""
        assert proc.stdout is not None
        unpacker = msgpack.Unpacker(raw=False)
        final: Mapping[str, object] | None = None
        while data := await proc.stdout.read(1 << 16):
            unpacker.feed(data)
            for message in unpacker:
                kind = message.get("type") if isinstance(message, dict) else None
                if kind == "frame":
                    self.hub.publish(job_id, message["frame"])
                elif kind == "channels":
                    self.hub.publish_channels(job_id, message["t"], message["channels"])
                elif kind in ("done", "error"):
                    final = message
        return final

    def _conclude(
        self,
        job_id: str,
        final: Mapping[str, object] | None,
        returncode: int | None,
        job_dir: Path,
    ) -> None:
        if final is not None and final.get("type") == "done":
            artifacts = [ArtifactInfo(**a) for a in final.get("artifacts", ())]  # type: ignore[attr-defined]
            summary = final.get("summary")
            self._finish(
                job_id,
                JobStatus.SUCCEEDED,
                summary=summary if isinstance(summary, dict) else {},
                artifacts=artifacts,
            )
        elif final is not None:
            self._finish(job_id, JobStatus.FAILED, error=str(final.get("message")))
        else:
            reason = _describe_exit(returncode)
            tail = _log_tail(job_dir / "worker.log")
            self._finish(job_id, JobStatus.FAILED, error=f"{reason}: {tail}" if tail else reason)

    # -- cancel ----------------------------------------------------------------------------

    def _kill_running(self, job_id: str) -> None:
        proc = self._procs.get(job_id)
        if proc is not None:
            kill_group(proc.pid)
