"""The service on a real Dask cluster: ``python -m api`` in a subprocess with
``WMDS_DASK_SCHEDULER``, a ``dask scheduler`` and two ``dask worker`` processes on loopback,
the workers in other working and data directories than the API (nothing shared on disk).
Submit, live WebSocket stream, artifacts with sha256, cancel, a worker SIGKILLed mid-job."""

from __future__ import annotations

import asyncio
import hashlib
import io
import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import dask_cluster  # tests/support, on pytest's pythonpath
import distributed  # noqa: F401  (a dev dependency: without it these tests fail, they do not skip)
import httpx
import pytest
import websockets
from mcap.reader import make_reader

pytestmark = pytest.mark.timeout(600)

SHORT = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": 2.0}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    c = dask_cluster.DaskCluster(tmp_path_factory.mktemp("dask"), n_workers=2)
    try:
        yield c.start()
    finally:
        c.stop()


@pytest.fixture(scope="module")
def server(cluster, server_factory):  # type: ignore[no-untyped-def]
    return server_factory(WMDS_DASK_SCHEDULER=cluster.address, WMDS_MAX_WORKERS="4")


async def read_stream(url: str) -> tuple[list[dict], dict]:
    frames = []
    async with websockets.connect(url, open_timeout=10) as ws:
        async for raw in ws:
            message = json.loads(raw)
            if message["type"] == "end":
                return frames, message
            frames.append(message)
    raise AssertionError(f"{url}: closed without an end message")


def worker_pids(cluster: Any) -> dict[str, int]:
    from distributed import Client

    with Client(cluster.address, timeout=30) as client:
        return {a: int(p) for a, p in client.run(os.getpid).items()}


def processing_worker(cluster: Any, job_id: str) -> str | None:
    from distributed import Client

    with Client(cluster.address, timeout=30) as client:
        for address, keys in client.processing().items():
            if f"wmds-job-{job_id}" in keys:
                return str(address)
    return None


def test_submit_stream_artifacts_on_cluster(server, cluster, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    job_id = http.post("/v1/jobs", json=SHORT).json()["id"]
    url = f"{server.ws_url}/v1/jobs/{job_id}/stream?rate_hz=0"
    frames, end = asyncio.run(asyncio.wait_for(read_stream(url), 120))
    job = h.wait_status(http, job_id, timeout_s=60)
    assert job["status"] == "succeeded", (job, server.log(), cluster.log())
    assert end["status"] == "succeeded" and end["dropped"] == 0 and end["metrics"] == job["metrics"]
    seqs = [f["seq"] for f in frames]
    assert len(seqs) > 50 and seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert frames[-1]["t"] == pytest.approx(2.0, abs=0.05)

    listing = {a["name"]: a for a in http.get(f"/v1/jobs/{job_id}/artifacts").json()["artifacts"]}
    assert set(listing) == {"run.mcap", "metrics.json"}  # no plots unless asked
    for name, info in listing.items():
        body = http.get(f"/v1/jobs/{job_id}/artifacts/{name}").content
        assert len(body) == info["size_bytes"]
        assert hashlib.sha256(body).hexdigest() == info["sha256"], name
    mcap = http.get(f"/v1/jobs/{job_id}/artifacts/run.mcap").content
    summary = make_reader(io.BytesIO(mcap)).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 0
    metrics = http.get(f"/v1/jobs/{job_id}/metrics").json()
    assert metrics["errors"]["ax"]["rms"] == job["metrics"]["errors.ax.rms"]

    # the files live in the API's data dir, written by the API; the workers kept none
    assert (server.data_dir / "jobs" / job_id / "artifacts" / "run.mcap").read_bytes() == mcap
    for i in range(2):
        wdir = cluster.base / f"worker{i}"
        assert not [p for p in wdir.rglob("*") if p.name in ("run.mcap", "metrics.json")]

    # the recorded frames replay after the end, the same as streamed live
    replayed, rend = asyncio.run(asyncio.wait_for(read_stream(url), 60))
    assert [f["seq"] for f in replayed] == seqs and rend["frames"] == len(seqs)


def test_plots_come_back_when_asked(server, cluster, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    job_id = http.post("/v1/jobs", json={**SHORT, "duration_s": 0.5, "plots": True}).json()["id"]
    job = h.wait_status(http, job_id, timeout_s=120)
    assert job["status"] == "succeeded", (job, server.log(), cluster.log())
    listing = {a["name"]: a for a in http.get(f"/v1/jobs/{job_id}/artifacts").json()["artifacts"]}
    plots = {"error_cdf.png", "timeseries.png", "workspace.png", "perception.png"}
    assert set(listing) == {"run.mcap", "metrics.json"} | plots
    for name in plots:
        body = http.get(f"/v1/jobs/{job_id}/artifacts/{name}").content
        assert body[:8] == b"\x89PNG\r\n\x1a\n", name
        assert hashlib.sha256(body).hexdigest() == listing[name]["sha256"], name


DATA = Path(__file__).resolve().parents[1] / "data"


def _upload(http: httpx.Client, name: str, data: bytes) -> str:
    r = http.post("/v1/uploads", files={"file": (name, data)})
    assert r.status_code in (200, 201), r.text
    return str(r.json()["id"])


def test_upload_jobs_run_on_the_cluster(server, cluster, tmp_path: Path,  # type: ignore[no-untyped-def]
                                        h: SimpleNamespace) -> None:
    """A trajectory on an uploaded tire: the API sends both uploads with the task (the
    workers see no file of the API); the metrics equal a local run of the same files."""
    from wmds_service.runner import run_to_directory, run_upload_to_directory
    from wmds_service.uploads import UploadStore

    rows = ["t_s,x_m,y_m,yaw_rad,speed_m_s"]
    rows += [f"{0.1 * k:.1f},{0.8 * k:.2f},0,0,8" for k in range(31)]
    csv = "\n".join(rows).encode()
    tir = (DATA / "MagicFormula61_Parameters.tir").read_bytes()
    http = httpx.Client(base_url=server.url, timeout=30)
    drive, tire = _upload(http, "drive.csv", csv), _upload(http, "mf61.tir", tir)
    body = {"trajectory": {"upload": drive}, "tire": {"upload": tire}, "setup": "dynCLC",
            "duration_s": 2.0}
    job = h.wait_status(http, http.post("/v1/jobs", json=body).json()["id"], timeout_s=240)
    assert job["status"] == "succeeded", (job, server.log(), cluster.log())
    remote = http.get(f"/v1/jobs/{job['id']}/metrics").json()
    assert remote["overrides"]["tire.file"].endswith("file.tir")

    store = UploadStore(tmp_path / "uploads")
    store.put("drive.csv", [csv])
    store.put("mf61.tir", [tir])
    local = run_upload_to_directory(
        {"kind": "trajectory", "id": drive}, store, "dynCLC", tmp_path / "out", duration_s=2.0,
        params={"tire.file": str(store.tire(tire))}, allow_tire_paths=True, plots=False)
    assert remote["errors"] == local["errors"] and remote["workspace"] == local["workspace"]

    # a library scenario on the uploaded tire alone
    body = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": 1.0,
            "tire": {"upload": tire}}
    job = h.wait_status(http, http.post("/v1/jobs", json=body).json()["id"], timeout_s=240)
    assert job["status"] == "succeeded", (job, server.log(), cluster.log())
    remote = http.get(f"/v1/jobs/{job['id']}/metrics").json()
    local = run_to_directory("horizontal8", "dynCLC", tmp_path / "lib", duration_s=1.0,
                             params={"tire.file": str(store.tire(tire))},
                             allow_tire_paths=True, plots=False)
    assert remote["errors"] == local["errors"]
    for i in range(2):  # nothing of the uploads stays on the workers
        wdir = cluster.base / f"worker{i}"
        assert not [p for p in wdir.rglob("*") if p.name in ("file.csv", "file.tir")]


def test_same_metrics_as_local_run(server, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from wmds_service.jobs.worker import summarize
    from wmds_service.runner import run_to_directory

    http = httpx.Client(base_url=server.url, timeout=10)
    job_id = http.post("/v1/jobs", json=SHORT).json()["id"]
    deadline = time.monotonic() + 120
    while http.get(f"/v1/jobs/{job_id}").json()["status"] in ("queued", "running"):
        assert time.monotonic() < deadline
        time.sleep(0.1)
    remote = http.get(f"/v1/jobs/{job_id}/metrics").json()
    local = run_to_directory("horizontal8", "dynCLC", tmp_path, duration_s=2.0)
    assert remote == json.loads((tmp_path / "metrics.json").read_text())
    assert http.get(f"/v1/jobs/{job_id}").json()["metrics"] == summarize(local)


def test_cancel_running_job_then_next_succeeds(server, cluster, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    job_id = http.post("/v1/jobs", json=h.LONG_JOB).json()["id"]
    h.wait_status(http, job_id, ("running",), timeout_s=60)
    address = h.wait_until(lambda: processing_worker(cluster, job_id), 30, "the job's worker")
    pid = worker_pids(cluster)[str(address)]
    time.sleep(0.5)
    t0 = time.monotonic()
    cancelled = http.delete(f"/v1/jobs/{job_id}")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"

    def freed() -> bool:  # the run stopped at its next frame, or its worker ended itself
        pids = worker_pids(cluster)
        return processing_worker(cluster, job_id) is None and (
            pids.get(str(address)) == pid or pid not in pids.values())

    h.wait_until(freed, 30, "the cancelled run to stop")
    print(f"\ncancel: the worker was free {time.monotonic() - t0:.1f} s after the cancel")
    assert http.get(f"/v1/jobs/{job_id}").json()["status"] == "cancelled"
    assert http.delete(f"/v1/jobs/{job_id}").status_code == 409
    nxt = http.post("/v1/jobs", json=SHORT).json()["id"]
    assert h.wait_status(http, nxt, timeout_s=120)["status"] == "succeeded"


def test_killed_worker_fails_its_job_alone(server, cluster, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    victim = http.post("/v1/jobs", json=h.LONG_JOB).json()["id"]
    h.wait_status(http, victim, ("running",), timeout_s=60)
    address = h.wait_until(lambda: processing_worker(cluster, victim), 30, "the victim's worker")
    pid = worker_pids(cluster)[str(address)]
    bystander = http.post("/v1/jobs", json=SHORT).json()["id"]
    os.kill(pid, signal.SIGKILL)  # the worker process, as a segfault would end it
    failed = h.wait_status(http, victim, timeout_s=60)
    assert failed["status"] == "failed"
    assert "Dask worker running this job died" in failed["error"], failed
    print(f"\nkilled worker: job failed with: {failed['error']}")
    assert str(address) in failed["error"]
    assert h.wait_status(http, bystander, timeout_s=120)["status"] == "succeeded"
    # the nanny brought the worker back; the victim was not run again anywhere
    from distributed import Client

    with Client(cluster.address, timeout=30) as client:
        client.wait_for_workers(2, timeout=120)
    time.sleep(1.0)
    again = http.get(f"/v1/jobs/{victim}").json()
    assert again["status"] == "failed" and again["error"] == failed["error"]
    assert processing_worker(cluster, victim) is None
    after = http.post("/v1/jobs", json=SHORT).json()["id"]
    assert h.wait_status(http, after, timeout_s=120)["status"] == "succeeded"


def test_worker_channel_refuses_wrong_token(server) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    job_id = http.post("/v1/jobs", json=SHORT).json()["id"]

    async def attempt() -> int | None:
        url = f"{server.ws_url}/internal/v1/jobs/{job_id}/worker"
        async with websockets.connect(url, additional_headers={"Authorization": "Bearer x"},
                                      open_timeout=10) as ws:
            with pytest.raises(websockets.ConnectionClosed) as info:
                await ws.recv()
            assert info.value.rcvd is not None
            return info.value.rcvd.code

    assert asyncio.run(attempt()) == 1008


def test_time_limit_and_restart_recovery(cluster, server_factory, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    server = server_factory(WMDS_DASK_SCHEDULER=cluster.address, WMDS_MAX_WORKERS="1",
                            WMDS_JOB_TIMEOUT_S="3")
    http = httpx.Client(base_url=server.url, timeout=10)
    slow = http.post("/v1/jobs", json=h.LONG_JOB).json()["id"]
    failed = h.wait_status(http, slow, timeout_s=60)
    assert failed["status"] == "failed" and "time limit of 3 s" in failed["error"], failed
    h.wait_until(lambda: processing_worker(cluster, slow) is None, 30, "the task to end")

    running = http.post("/v1/jobs", json=h.LONG_JOB).json()["id"]
    h.wait_status(http, running, ("running",), timeout_s=60)
    queued = http.post("/v1/jobs", json=SHORT).json()["id"]
    assert http.get(f"/v1/jobs/{queued}").json()["status"] == "queued"
    server.kill()
    # the worker noticed the API is gone and stopped the run
    h.wait_until(lambda: processing_worker(cluster, running) is None, 30,
                 "the orphaned task to stop")
    server.env.pop("WMDS_JOB_TIMEOUT_S")  # a loaded machine may take longer for the next one
    server.start()
    http = httpx.Client(base_url=server.url, timeout=10)
    lost = http.get(f"/v1/jobs/{running}").json()
    assert lost["status"] == "failed" and lost["error"] == "server restarted during run"
    done = h.wait_status(http, queued, timeout_s=120)
    assert done["status"] == "succeeded", (done, server.log()[-2000:])
    assert http.get(f"/v1/jobs/{running}").json() == lost
