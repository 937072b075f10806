"""The API side of a remote job (:class:`DaskJobExecutor.serve_worker`) against scripted
worker connections, no cluster: claim once, frames to the hub and the recording, artifacts
checked by size and sha256, a dropped connection fails the job, a second attempt is refused."""

from __future__ import annotations

import asyncio
import hashlib
from pathlib import Path
from typing import Any

import msgpack  # type: ignore[import-untyped]
import pytest

from wmds_service.jobs.dask_backend import DaskJobExecutor, _Remote
from wmds_service.jobs.models import JobSpec, JobStatus
from wmds_service.jobs.service import end_message
from wmds_service.jobs.store import JobStore
from wmds_service.jobs.streams import StreamHub, read_frames
from wmds_service.scaleout.remote_job import CLOSE_ALREADY_CLAIMED


class ScriptedWorker:
    """Plays a worker: sends ``script`` (after the API's go), records what the API sends."""

    def __init__(self, script: list[dict[str, Any]]) -> None:
        self.script = [msgpack.packb(m, use_bin_type=True) for m in script]
        self.sent: list[dict[str, Any]] = []
        self.closed: tuple[int, str] | None = None

    async def receive(self) -> bytes | None:
        await asyncio.sleep(0)
        return self.script.pop(0) if self.script else None

    async def send(self, data: bytes) -> None:
        self.sent.append(msgpack.unpackb(data, raw=False))

    async def close(self, code: int, reason: str) -> None:
        self.closed = (code, reason)


def _executor(tmp_path: Path) -> tuple[DaskJobExecutor, JobStore, str]:
    store = JobStore(tmp_path / "jobs.sqlite3")
    executor = DaskJobExecutor(store, StreamHub(64), tmp_path / "jobs", end_message,
                               scheduler="tcp://127.0.0.1:1", callback_url="http://x:1",
                               max_workers=2, job_timeout_s=30.0)
    job, _ = store.create(JobSpec(scenario="horizontal8", setup="dynCLC", duration_s=1.0))
    executor._remote[job.id] = _Remote(job_id=job.id, token="secret")
    (tmp_path / "jobs" / job.id).mkdir(parents=True)
    return executor, store, job.id


HELLO = {"type": "hello", "worker": "tcp://10.1.1.1:4000", "host": "node7", "pid": 42}
FRAMES = [{"seq": i, "t": 0.01 * i, "ax": 0.5 * i} for i in range(5)]


def _frames_msg() -> dict[str, Any]:
    return {"type": "frames", "data": b"".join(msgpack.packb(f) for f in FRAMES)}


def _artifact(name: str, data: bytes, sha: str | None = None) -> list[dict[str, Any]]:
    return [{"type": "artifact", "name": name, "size_bytes": len(data),
             "sha256": sha or hashlib.sha256(data).hexdigest()},
            {"type": "data", "data": data[:3]}, {"type": "data", "data": data[3:]}]


def test_success_records_frames_and_checked_artifacts(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    sub = executor.hub.subscribe(job_id, 0.0)
    blob = b"0123456789" * 7
    worker = ScriptedWorker([HELLO, _frames_msg(), *_artifact("run.mcap", blob),
                             *_artifact("plots/a.png", b"png!"),
                             {"type": "done", "summary": {"errors.ax.rms": 0.25}}])
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.SUCCEEDED
    assert job.summary == {"errors.ax.rms": 0.25}
    assert [m["type"] for m in worker.sent] == ["go", "ack"]
    arts = {a.name: a for a in store.artifacts(job_id)}
    assert arts["run.mcap"].sha256 == hashlib.sha256(blob).hexdigest()
    adir = tmp_path / "jobs" / job_id / "artifacts"
    assert (adir / "run.mcap").read_bytes() == blob
    assert (adir / "plots" / "a.png").read_bytes() == b"png!"
    assert read_frames(tmp_path / "jobs" / job_id / "stream.msgpack") == FRAMES
    assert [f["seq"] for f in list(sub._queue)] == [f["seq"] for f in FRAMES]
    # the token is spent: the scheduler re-running the task gets refused
    again = ScriptedWorker([HELLO])
    asyncio.run(executor.serve_worker(job_id, "secret", again))
    assert again.closed is not None and again.closed[0] == CLOSE_ALREADY_CLAIMED
    assert again.sent == []


def test_dropped_connection_fails_job_and_repeat_is_refused(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    worker = ScriptedWorker([HELLO, _frames_msg()])  # then the connection drops
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.FAILED and job.error is not None
    assert "Dask worker running this job died" in job.error
    assert "tcp://10.1.1.1:4000" in job.error and "node7" in job.error
    assert "after 5 frames" in job.error
    assert store.artifacts(job_id) == []
    # the partial recording is sealed for replay
    assert read_frames(tmp_path / "jobs" / job_id / "stream.msgpack") == FRAMES
    rerun = ScriptedWorker([HELLO, _frames_msg(), {"type": "done", "summary": {}}])
    asyncio.run(executor.serve_worker(job_id, "secret", rerun))
    assert rerun.closed is not None and rerun.closed[0] == CLOSE_ALREADY_CLAIMED
    after = store.get(job_id)
    assert after is not None and after.status is JobStatus.FAILED and after.error == job.error


@pytest.mark.parametrize("token", [None, "", "secreT", "secret-but-longer"])
def test_wrong_token_is_refused_and_job_stays_queued(tmp_path: Path, token: str | None) -> None:
    executor, store, job_id = _executor(tmp_path)
    worker = ScriptedWorker([HELLO])
    asyncio.run(executor.serve_worker(job_id, token, worker))
    assert worker.closed is not None and worker.closed[0] == 1008
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.QUEUED
    # and the right token still works afterwards
    ok = ScriptedWorker([HELLO, {"type": "done", "summary": {}}])
    asyncio.run(executor.serve_worker(job_id, "secret", ok))
    assert store.get(job_id).status is JobStatus.SUCCEEDED  # type: ignore[union-attr]


def test_corrupt_artifact_fails_job(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    blob = b"abcdefgh"
    worker = ScriptedWorker([HELLO, *_artifact("run.mcap", blob, sha="0" * 64),
                             {"type": "done", "summary": {}}])
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.FAILED and job.error is not None
    assert "run.mcap" in job.error and "sha256" in job.error
    assert not (tmp_path / "jobs" / job_id / "artifacts" / "run.mcap").exists()
    assert store.artifacts(job_id) == []


def test_artifact_name_escaping_folder_fails_job(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    worker = ScriptedWorker([HELLO, *_artifact("../../evil", b"xxxx"),
                             {"type": "done", "summary": {}}])
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.FAILED and "evil" in (job.error or "")
    assert not (tmp_path / "evil").exists()


def test_error_message_is_the_jobs(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    worker = ScriptedWorker([HELLO, {"type": "error", "message": "params.x: unknown"}])
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    job = store.get(job_id)
    assert job is not None and job.status is JobStatus.FAILED and job.error == "params.x: unknown"


def test_cancelled_before_claim_is_refused(tmp_path: Path) -> None:
    executor, store, job_id = _executor(tmp_path)
    store.transition(job_id, JobStatus.QUEUED, JobStatus.CANCELLED)
    worker = ScriptedWorker([HELLO, {"type": "done", "summary": {}}])
    asyncio.run(executor.serve_worker(job_id, "secret", worker))
    assert worker.closed is not None and worker.closed[0] == CLOSE_ALREADY_CLAIMED
    assert store.get(job_id).status is JobStatus.CANCELLED  # type: ignore[union-attr]


# -- the uploads a remote job takes along ---------------------------------------------------


def test_a_sumo_zip_and_a_tire_travel_and_keep_their_ids(tmp_path: Path) -> None:
    import io
    import zipfile

    from wmds_service.scaleout.remote_job import local_params, store_uploads, upload_files
    from wmds_service.scenarios.sumo_generate import generate_scenario
    from wmds_service.uploads import UploadStore

    scn = generate_scenario(tmp_path / "gen", network="grid", size=3, seed=5, end_s=40.0,
                            period_s=4.0, tls="all")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for path in (scn.config, scn.net, scn.routes):
            zf.write(path, f"city/{path.name}")
    api = UploadStore(tmp_path / "api")
    zipped, _ = api.put("city.zip", [buf.getvalue()])
    tire, _ = api.put("mf61.tir", [(Path(__file__).parents[1] / "data" /
                                    "MagicFormula61_Parameters.tir").read_bytes()])
    spec = JobSpec(scenario=f"upload:sumo:{zipped.id}", setup="dynCLC",
                   params={"tire.file": str(api.tire(tire.id))},
                   upload={"kind": "sumo", "id": zipped.id, "config": "city/" + scn.config.name,
                           "ego": "veh0", "begin_s": None, "end_s": None})
    files = upload_files(spec, api)
    assert set(files) == {zipped.id, tire.id}
    assert files[zipped.id] == ("city.zip", buf.getvalue())

    worker = store_uploads(files, tmp_path / "worker")
    config = worker.sumo_config(zipped.id, "city/" + scn.config.name)
    assert config.read_bytes() == scn.config.read_bytes()
    params = local_params(spec, files, worker)
    assert params["tire.file"] == str(worker.tire(tire.id))  # the worker's copy, same bytes
    assert Path(params["tire.file"]).read_bytes() == api.tire(tire.id).read_bytes()

    other = io.BytesIO()  # a valid zip, other bytes than the id says
    with zipfile.ZipFile(other, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in (scn.config, scn.net, scn.routes):
            zf.write(path, f"city/{path.name}")
    damaged = {zipped.id: ("city.zip", other.getvalue())}
    with pytest.raises(RuntimeError, match=f"upload {zipped.id} .* damaged"):
        store_uploads(damaged, tmp_path / "worker2")


def test_a_library_job_takes_no_files(tmp_path: Path) -> None:
    from wmds_service.scaleout.remote_job import upload_files
    from wmds_service.uploads import UploadStore

    spec = JobSpec(scenario="horizontal8", setup="dynCLC",
                   params={"tire.file": "MagicFormula61_Parameters.tir"})
    assert upload_files(spec, UploadStore(tmp_path / "up")) == {}
