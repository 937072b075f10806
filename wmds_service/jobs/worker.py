"""Worker process: runs one job and reports to the server through its stdout pipe.

Started by the executor as ``python -m wmds_service.jobs.worker JOB_ID JOB_DIR`` in a new
process group (libsumo holds one simulation per process, numba and SUMO state stay per job).

Protocol: the worker writes msgpack maps to the pipe it got as stdout, ``{"type": "frame",
"frame": {...}}`` during the run (with ``live_channels`` in ``job.json`` also ``{"type":
"channels", "t": s, "channels": {topic: {field: value}}}``, the ``run.mcap`` channels of each
streamed step, for the Foxglove server) and one final ``{"type": "done", "summary": {...},
"artifacts": [...]}`` or ``{"type": "error", "message": "..."}``. Everything else the run
prints goes to stderr (the job's ``worker.log``). The server keeps the worker's stdin open and
never writes to it: end of file there means the server died, and the worker kills its group.

Files in ``JOB_DIR``: ``job.json`` (input), ``work/`` (the run writes here), ``artifacts/``
(each finished file is moved here by an atomic rename after its sha256 is taken),
``stream.msgpack`` (the frames, for replay; written as ``stream.msgpack.part`` first).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import math
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import msgpack  # type: ignore[import-untyped]

from wmds_service.errors import InputError
from wmds_service.jobs.models import ArtifactInfo, JobSpec

if TYPE_CHECKING:
    from wmds_service.runner import ChannelCallback
    from wmds_service.uploads import UploadStore

WORKER_MODULE = "wmds_service.jobs.worker"
STREAM_FILE = "stream.msgpack"
PART_SUFFIX = ".part"


def plain_frame(frame: Mapping[str, Any]) -> dict[str, float | int | None]:
    """A frame with plain Python numbers; NaN and infinities become None (JSON has neither)."""
    out: dict[str, float | int | None] = {}
    for key, value in frame.items():
        if key == "seq":
            out[key] = int(value)
            continue
        number = float(value)
        out[str(key)] = number if math.isfinite(number) else None
    return out


# Headline metrics of wmds_service.metrics, by dotted path, where present.
HEADLINE_KEYS: tuple[str, ...] = tuple(
    f"errors.{axis}.{stat}"
    for axis in ("ax", "ay", "yaw_acc")
    for stat in ("rms", "p95_abs", "max_abs")
) + (
    "workspace.max_distance_m",
    "workspace.max_tilt_rad",
    "actuators.friction_utilization_max",
    "actuators.power_peak_w",
    "actuators.energy_j",
    "perception.score",
    "simulated.jerk_p99_abs",
)


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            number = float(value)
            if math.isfinite(number):
                out[name] = number
    return out


def summarize(metrics: Mapping[str, Any]) -> dict[str, float]:
    """Headline metrics of a run, by dotted key (``errors.ax.rms``): plain finite floats.

    The keys of :data:`HEADLINE_KEYS` that the run has; if it has none of them (another
    metrics layout), every finite number of the first two levels.
    """
    flat = _flatten(metrics)
    headline = {key: flat[key] for key in HEADLINE_KEYS if key in flat}
    if headline:
        return headline
    return {key: value for key, value in flat.items() if key.count(".") <= 1}


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's content."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def publish_artifacts(work_dir: Path, artifact_dir: Path) -> list[ArtifactInfo]:
    """Hash every file under ``work_dir`` and rename it into ``artifact_dir``.

    A file appears under its final name only complete (rename within one file system), so
    a reader never sees a partial artifact.
    """
    infos = []
    for path in sorted(p for p in work_dir.rglob("*") if p.is_file()):
        name = path.relative_to(work_dir).as_posix()
        with path.open("rb") as f:
            os.fsync(f.fileno())
        info = ArtifactInfo(name=name, size_bytes=path.stat().st_size, sha256=sha256_file(path))
        target = artifact_dir / name
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
        infos.append(info)
    artifact_dir.mkdir(parents=True, exist_ok=True)
    _fsync_dir(artifact_dir)
    return infos


PARENT_PID_ENV = "WMDS_WORKER_PARENT_PID"


def _die_with_parent() -> None:
    """Ask the kernel for SIGKILL when the server dies (Linux), whatever holds the GIL.

    The stdin watch below also takes the process group down, but it is a Python thread and
    cannot run while a compiled kernel holds the GIL.
    """
    parent = os.environ.get(PARENT_PID_ENV)
    if not sys.platform.startswith("linux") or parent is None:
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != int(parent):  # the server died before the request took effect
        os.killpg(os.getpgrp(), signal.SIGKILL)


def _watch_parent(stdin: IO[bytes]) -> None:
    """Block on stdin; at end of file the server is gone, so take the process group down."""
    try:
        while stdin.read(65536):
            pass
    finally:
        os.killpg(os.getpgrp(), signal.SIGKILL)


class _Channel:
    """Messages to the server, one msgpack map each."""

    def __init__(self, fd: int) -> None:
        self._out = os.fdopen(fd, "wb")
        self._lock = threading.Lock()

    def send(self, message: Mapping[str, object]) -> None:
        data = msgpack.packb(message, use_bin_type=True)
        with self._lock:
            self._out.write(data)
            self._out.flush()


def run_spec(spec: JobSpec, uploads: UploadStore, work_dir: Path, *,
             on_channels: ChannelCallback | None = None, **options: Any) -> Mapping[str, Any]:
    """Run one job's spec into ``work_dir`` and return its metrics: an upload job
    (``spec.upload``) from ``uploads``, else the library scenario (``on_channels`` only
    there). ``options``: ``on_sample``, ``sample_every``, ``seed`` of
    :func:`wmds_service.runner.run_to_directory`. Tire paths are allowed: the service checked
    the spec at submit (a ``tire.file`` is a shipped name or a file of the upload store)."""
    from wmds_service.runner import run_to_directory, run_upload_to_directory

    common: dict[str, Any] = {"duration_s": spec.duration_s,
                              "params": dict(spec.params) or None, "allow_tire_paths": True,
                              "plots": spec.plots, **options}
    if spec.upload is not None:
        return run_upload_to_directory(spec.upload, uploads, spec.setup, work_dir, **common)
    return run_to_directory(spec.scenario, spec.setup, work_dir, on_channels=on_channels,
                            **common)


def run_job(job_dir: Path, send: Callable[[Mapping[str, object]], None]) -> int:
    """Run the job described by ``job_dir/job.json`` and report through ``send``.

    Parameters
    ----------
    job_dir : Path
        The job's folder.
    send : callable
        Takes one message dict.

    Returns
    -------
    int
        Process exit status: 0 on success, 1 on failure.
    """
    config = json.loads((job_dir / "job.json").read_text())
    spec = JobSpec.from_dict(config["spec"])
    work_dir = job_dir / "work"
    work_dir.mkdir(parents=True, exist_ok=True)
    stream_part = job_dir / (STREAM_FILE + PART_SUFFIX)
    with stream_part.open("wb") as record:

        def on_sample(frame: Mapping[str, Any]) -> None:
            plain = plain_frame(frame)
            record.write(msgpack.packb(plain))
            send({"type": "frame", "frame": plain})

        def on_channels(t: float, channels: Mapping[str, Mapping[str, Any]]) -> None:
            send({"type": "channels", "t": float(t),
                  "channels": {topic: plain_frame(fields) for topic, fields in channels.items()}})

        try:
            from wmds_service.uploads import UploadStore

            metrics = run_spec(
                spec, UploadStore(Path(config["uploads_dir"])), work_dir, on_sample=on_sample,
                on_channels=on_channels if config.get("live_channels") else None,
                sample_every=int(config.get("sample_every", 20)),
                seed=int(config.get("seed", 0)))
            summary = summarize(metrics)
        except Exception as error:  # every failure is the job's, reported to the server
            traceback.print_exc()
            message = (
                str(error) if isinstance(error, InputError) else f"{type(error).__name__}: {error}"
            )
            send({"type": "error", "message": message})
            return 1
    os.replace(stream_part, job_dir / STREAM_FILE)
    artifacts = publish_artifacts(work_dir, job_dir / "artifacts")
    send(
        {
            "type": "done",
            "summary": summary,
            "artifacts": [
                {"name": a.name, "size_bytes": a.size_bytes, "sha256": a.sha256} for a in artifacts
            ],
        }
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m wmds_service.jobs.worker JOB_ID JOB_DIR``."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m wmds_service.jobs.worker JOB_ID JOB_DIR", file=sys.stderr)
        return 2
    job_dir = Path(args[1])
    _die_with_parent()
    # The pipe is ours alone: stray prints of the run (SUMO, numba) go to the log instead.
    channel = _Channel(os.dup(1))
    os.dup2(2, 1)
    threading.Thread(target=_watch_parent, args=(sys.stdin.buffer,), daemon=True).start()

    try:
        import wmds_service.runner  # noqa: F401  (a broken stack fails here, with its message)
    except Exception as error:
        traceback.print_exc()
        channel.send({"type": "error", "message": f"cannot load the simulation: {error}"})
        return 1
    return run_job(job_dir, channel.send)


def warm_main(job_id: str, job_dir: str, frames: Any, lifeline: Any) -> None:
    """Entry of a job process forked from the warm server (:mod:`wmds_service.processes.warm`).

    The same job as :func:`main`, with the stack already imported: the process becomes the
    leader of a new session (the executor kills its group), works in ``job_dir`` (how
    :func:`wmds_service.jobs.executor.is_worker_of` recognises it after a server restart),
    sends its messages to the ``frames`` pipe, prints to ``job_dir/worker.log``, and kills
    its group when the server's end of ``lifeline`` closes (the server died) or, through
    ``PR_SET_PDEATHSIG``, when the fork server dies. Ends the process with the job's exit
    status.

    Parameters
    ----------
    job_id : str
    job_dir : str
    frames, lifeline : multiprocessing.connection.Connection
        Write end of the message pipe; read end of the pipe the server never writes to.
    """
    code = 1
    try:
        os.setsid()
        os.chdir(job_dir)
        log = os.open(Path(job_dir) / "worker.log", os.O_WRONLY | os.O_CREAT | os.O_APPEND,
                      0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        from wmds_service.processes.env import child_env

        os.environ.update(child_env())  # headless SDL, unbuffered, this tree on the path
        if sys.platform.startswith("linux"):
            with contextlib.suppress(OSError, AttributeError):
                ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)
        channel = _Channel(os.dup(frames.fileno()))
        frames.close()
        threading.Thread(target=_watch_lifeline, args=(lifeline,), daemon=True).start()
        code = run_job(Path(job_dir), channel.send)
    except BaseException:  # noqa: BLE001 - reported through the log and the exit status
        traceback.print_exc()
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)


def _watch_lifeline(lifeline: Any) -> None:
    """Block on the server's pipe; at end of file the server is gone: take the group down."""
    try:
        while True:
            lifeline.recv_bytes()
    except (EOFError, OSError):
        pass
    finally:
        os.killpg(os.getpgrp(), signal.SIGKILL)


if __name__ == "__main__":
    sys.exit(main())
