"""A service job as a Dask task: runs on a worker, reports to the API over a WebSocket.

The API (:class:`wmds_service.jobs.dask_backend.DaskJobExecutor`) submits
:func:`run_remote_job` with the job's id, spec, the API's internal URL and a per-job token.
The worker shares no file system with the API; everything goes back over one WebSocket to
``{api}/internal/v1/jobs/{id}/worker`` (``Authorization: Bearer <token>``), as msgpack maps of
at most :data:`MAX_MESSAGE_BYTES` (the API's WebSocket message limit is 64 KiB):

worker -> API
    ``hello`` (worker address, host, pid); ``frames`` (``data``: concatenated msgpack frames,
    flushed every :data:`FLUSH_BYTES` or :data:`FLUSH_S`); per artifact one ``artifact``
    (``name``, ``size_bytes``, ``sha256``) then ``data`` chunks; last ``done`` (``summary``)
    or ``error`` (``message``).
API -> worker
    ``go`` once the job is claimed (queued -> running); ``cancel`` at any time; ``ack`` after
    ``done`` was recorded. The API closes with :data:`CLOSE_ALREADY_CLAIMED` when the job was
    started before (its first worker died and the scheduler re-ran the task) or is no longer
    queued: the task then returns without running, so a job never runs twice.

Upload jobs (a trajectory, a SUMO scenario zip, the mining of one, an uploaded tire): the API
sends the stored uploads the job needs (:func:`upload_files`: id -> original name and bytes) as
an argument of the task; the worker stores them again in an upload store of its own
(:func:`store_uploads`, the same checks as at the API; content-addressed, so each gets the id
it had) and runs the job from there.

The run happens in the worker process itself (warm: imports and kernels loaded by the
preload), so a crash takes that worker down; its nanny restarts it and the API fails the job
when the connection drops.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import threading
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import msgpack  # type: ignore[import-untyped]

if TYPE_CHECKING:
    from wmds_service.jobs.models import JobSpec
    from wmds_service.uploads import UploadStore

WORKER_PATH = "/internal/v1/jobs/{job_id}/worker"
CLOSE_ALREADY_CLAIMED = 4409
MAX_MESSAGE_BYTES = 60 * 1024
CHUNK_BYTES = 48 * 1024
FLUSH_BYTES = 32 * 1024
FLUSH_S = 0.05
CONNECT_TIMEOUT_S = 15.0
GO_TIMEOUT_S = 30.0
STOP_GRACE_S = 3.0
EXIT_STUCK = 70  # exit status of a worker that ended itself for a run that did not stop


class _Cancelled(Exception):
    """The API asked the run to stop."""


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _ws_url(api_url: str, job_id: str) -> str:
    base = api_url.rstrip("/")
    if base.startswith("https://"):
        base = "wss://" + base[len("https://"):]
    elif base.startswith("http://"):
        base = "ws://" + base[len("http://"):]
    return base + WORKER_PATH.format(job_id=job_id)


def _pack(message: Mapping[str, Any]) -> bytes:
    return msgpack.packb(message, use_bin_type=True)


TIRE_FILE_KEY = "tire.file"
UploadFiles = dict[str, tuple[str, bytes]]  # upload id -> (original file name, content)


def upload_files(spec: JobSpec, store: UploadStore) -> UploadFiles:
    """The stored uploads a job needs, by id: its trajectory or SUMO zip (``spec.upload``)
    and an uploaded tire (a ``tire.file`` parameter inside ``store``). Empty for a library
    job with a shipped tire."""
    ids = []
    if spec.upload is not None and "id" in spec.upload:
        ids.append(str(spec.upload["id"]))
    tire = spec.params.get(TIRE_FILE_KEY)
    if isinstance(tire, str):
        path = Path(tire).resolve()
        if path.is_relative_to(store.root):
            ids.append(path.relative_to(store.root).parts[0])
    out: UploadFiles = {}
    for upload_id in ids:
        up = store.get(upload_id)
        out[upload_id] = (up.filename, up.file.read_bytes())
    return out


def store_uploads(files: UploadFiles, root: Path) -> UploadStore:
    """Store ``files`` in a new upload store under ``root`` (checked as at the API); each
    must come out with the id it was sent under (its sha256)."""
    from wmds_service.uploads import UploadStore

    store = UploadStore(root)
    for upload_id, (filename, data) in files.items():
        up, _new = store.put(filename, [data])
        if up.id != upload_id:
            raise RuntimeError(f"upload {upload_id} ('{filename}') arrived with sha256 "
                               f"{up.id}: damaged on the way")
    return store


def local_params(spec: JobSpec, files: UploadFiles, store: UploadStore) -> dict[str, Any]:
    """The job's parameters with an uploaded tire's ``tire.file`` pointing into ``store``."""
    params: dict[str, Any] = dict(spec.params)
    tire = params.get(TIRE_FILE_KEY)
    if isinstance(tire, str) and Path(tire).parent.name in files:
        params[TIRE_FILE_KEY] = str(store.tire(Path(tire).parent.name))
    return params


def run_remote_job(job_id: str, spec: Mapping[str, Any], sample_every: int, api_url: str,
                   token: str, files: UploadFiles | None = None) -> dict[str, Any]:
    """Run one service job on this Dask worker and report it to the API at ``api_url``
    (``files``: the uploads it needs, :func:`upload_files`).

    Returns
    -------
    dict
        ``{"status": "reported" | "refused" | "cancelled", ...}``: what happened, for the
        API's log; the job's outcome itself went over the WebSocket.

    Raises
    ------
    RuntimeError
        The API could not be reached (the message names the worker and the URL).
    """
    from websockets.exceptions import ConnectionClosed, WebSocketException
    from websockets.sync.client import connect

    worker = _worker_address()
    url = _ws_url(api_url, job_id)
    kwargs: dict[str, Any] = {"additional_headers": {"Authorization": f"Bearer {token}"},
                              "open_timeout": CONNECT_TIMEOUT_S, "max_size": MAX_MESSAGE_BYTES,
                              "proxy": None, "compression": None}
    try:
        ws = connect(url, **kwargs)
    except (OSError, WebSocketException, TimeoutError) as exc:
        raise RuntimeError(f"the Dask worker {worker} could not reach the API at {api_url}: "
                           f"{exc}") from exc
    with ws:
        try:
            ws.send(_pack({"type": "hello", "worker": worker, "host": socket.gethostname(),
                           "pid": os.getpid()}))
            reply = msgpack.unpackb(ws.recv(timeout=GO_TIMEOUT_S), raw=False)
        except ConnectionClosed as exc:
            reason = exc.rcvd.reason if exc.rcvd is not None else "closed"
            return {"status": "refused", "reason": reason}
        if not isinstance(reply, dict) or reply.get("type") != "go":
            return {"status": "refused", "reason": f"unexpected reply {reply!r}"}
        return _run(ws, spec, sample_every, files or {})


def _run(ws: Any, spec: Mapping[str, Any], sample_every: int, files: UploadFiles
         ) -> dict[str, Any]:
    from websockets.exceptions import ConnectionClosed

    from wmds_service.errors import InputError
    from wmds_service.jobs.models import JobSpec
    from wmds_service.jobs.worker import plain_frame, sha256_file, summarize

    cancel = threading.Event()
    acked = threading.Event()

    def listen() -> None:
        try:
            for raw in ws:
                message = msgpack.unpackb(raw, raw=False)
                kind = message.get("type") if isinstance(message, dict) else None
                if kind == "cancel":
                    cancel.set()
                elif kind == "ack":
                    acked.set()
        except (ConnectionClosed, ValueError):
            pass
        cancel.set()  # the API went away: nobody to report to, stop the run
        acked.set()

    ended = threading.Event()

    def watchdog() -> None:
        """After a cancel (or the API going away) the run stops at its next frame; a run in
        a phase without frames (writing the MCAP) or stuck in compiled code gets
        :data:`STOP_GRACE_S`, then this worker process ends itself and its nanny starts a
        fresh one, so a cancelled job never holds a worker."""
        cancel.wait()
        if not ended.wait(STOP_GRACE_S):
            print(f"wmds: run did not stop {STOP_GRACE_S:g} s after cancel; ending worker",
                  flush=True)
            os._exit(EXIT_STUCK)

    threading.Thread(target=listen, name="wmds-remote-job-listen", daemon=True).start()
    threading.Thread(target=watchdog, name="wmds-remote-job-watchdog", daemon=True).start()
    pending: list[bytes] = []
    size = [0, time.monotonic()]

    def flush() -> None:
        if pending:
            ws.send(_pack({"type": "frames", "data": b"".join(pending)}))
            pending.clear()
        size[0], size[1] = 0, time.monotonic()

    def on_sample(frame: Mapping[str, Any]) -> None:
        if cancel.is_set():
            raise _Cancelled
        packed = msgpack.packb(plain_frame(frame))
        pending.append(packed)
        size[0] += len(packed)
        if size[0] >= FLUSH_BYTES or time.monotonic() - size[1] >= FLUSH_S:
            flush()

    job = JobSpec.from_dict(spec)
    root = Path(tempfile.mkdtemp(prefix="wmds-job-"))
    work = root / "work"
    try:
        try:
            metrics = _run_spec(job, files, root, work, on_sample, int(sample_every))
            summary = summarize(metrics)
            flush()
        except _Cancelled:
            return {"status": "cancelled"}
        except ConnectionClosed:
            return {"status": "cancelled", "reason": "the API closed the connection"}
        except Exception as error:  # every failure of the run is the job's, reported
            traceback.print_exc()
            message = (str(error) if isinstance(error, InputError)
                       else f"{type(error).__name__}: {error}")
            ws.send(_pack({"type": "error", "message": message}))
            return {"status": "reported", "error": message}
        for path in sorted(p for p in work.rglob("*") if p.is_file()):
            ws.send(_pack({"type": "artifact", "name": path.relative_to(work).as_posix(),
                           "size_bytes": path.stat().st_size, "sha256": sha256_file(path)}))
            with path.open("rb") as f:
                for block in iter(lambda: f.read(CHUNK_BYTES), b""):
                    ws.send(_pack({"type": "data", "data": block}))
        ws.send(_pack({"type": "done", "summary": summary}))
        # the listener owns recv: it sees the API's ack (or the connection closing)
        acked.wait(GO_TIMEOUT_S)
        return {"status": "reported"}
    finally:
        ended.set()
        shutil.rmtree(root, ignore_errors=True)


def _run_spec(job: JobSpec, files: UploadFiles, root: Path, work: Path,
              on_sample: Any, sample_every: int) -> Mapping[str, Any]:
    """Run ``job`` into ``work`` as the local worker does, from the uploads in ``files``
    stored again under ``root`` (an uploaded tire's ``tire.file`` pointed there)."""
    import dataclasses

    from wmds_service.jobs.worker import run_spec

    store = store_uploads(files, root / "uploads")
    local = dataclasses.replace(job, params=local_params(job, files, store))
    return run_spec(local, store, work, on_sample=on_sample, sample_every=sample_every)
