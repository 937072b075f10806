"""End to end against real ``python -m api`` servers on free loopback ports: submit, stream
over real WebSocket clients, results, fan-out with a never-reading subscriber, cancel,
SIGKILL and restart. Jobs are real (short) simulation runs."""

from __future__ import annotations

import asyncio
import hashlib
import io
import json
import socket
import subprocess
import sys
import time
from types import SimpleNamespace

import httpx
import pytest
import websockets
from mcap.reader import make_reader

pytestmark = pytest.mark.timeout(240)

N_READERS = 10


@pytest.fixture(scope="module")
def server(server_factory):  # type: ignore[no-untyped-def]
    """One worker slot, so a second job waits while the first runs."""
    return server_factory(WMDS_MAX_WORKERS="1")


async def read_stream(url: str, connected: asyncio.Event | None = None) -> tuple[list[dict], dict]:
    """Frames and end message of one WebSocket subscription; ``connected`` is set once the
    server accepted it."""
    frames = []
    async with websockets.connect(url, open_timeout=10) as ws:
        if connected is not None:
            connected.set()
        async for raw in ws:
            message = json.loads(raw)
            if message["type"] == "end":
                return frames, message
            frames.append(message)
    raise AssertionError(f"{url}: closed without an end message")


def wall_time_s(job: dict) -> float:
    from datetime import datetime

    start = datetime.fromisoformat(job["started_at"])
    end = datetime.fromisoformat(job["finished_at"])
    return (end - start).total_seconds()


def test_submit_stream_metrics_and_mcap(server, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    created = http.post("/v1/jobs", json=h.SHORT_JOB)
    assert created.status_code == 201, created.text
    job_id = created.json()["id"]
    assert created.headers["location"] == f"/v1/jobs/{job_id}"

    url = f"{server.ws_url}/v1/jobs/{job_id}/stream?rate_hz=0"
    frames, end = asyncio.run(asyncio.wait_for(read_stream(url), 120))
    job = h.wait_status(http, job_id, timeout_s=30)
    assert job["status"] == "succeeded", job
    assert end["status"] == "succeeded" and end["dropped"] == 0
    assert end["frames"] == len(frames) > 0
    assert end["metrics"] == job["metrics"]
    seqs = [f["seq"] for f in frames]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "rate_hz=0 must not skip frames"
    print(f"\ne2e: {len(frames)} frames live, job wall time {wall_time_s(job):.2f} s")

    metrics = http.get(f"/v1/jobs/{job_id}/metrics")
    assert metrics.status_code == 200 and isinstance(metrics.json(), dict) and metrics.json()

    listing = {a["name"]: a for a in http.get(f"/v1/jobs/{job_id}/artifacts").json()["artifacts"]}
    mcap = http.get(f"/v1/jobs/{job_id}/artifacts/run.mcap")
    assert mcap.status_code == 200
    assert len(mcap.content) == listing["run.mcap"]["size_bytes"]
    assert hashlib.sha256(mcap.content).hexdigest() == listing["run.mcap"]["sha256"]
    reader = make_reader(io.BytesIO(mcap.content))
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 0
    count = sum(1 for _ in reader.iter_messages())
    assert count == summary.statistics.message_count
    print(f"e2e: run.mcap {len(mcap.content)} bytes, {count} messages")


def _never_reading_socket() -> socket.socket:
    """A TCP socket with a tiny receive buffer, so backpressure reaches the server fast."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    return sock


def test_fan_out_with_never_reading_subscriber_and_cancel(server, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=server.url, timeout=10)
    blocker = http.post("/v1/jobs", json=h.LONG_JOB).json()
    h.wait_status(http, blocker["id"], ("running",), timeout_s=30)
    target = http.post("/v1/jobs", json=h.SHORT_JOB).json()
    assert target["status"] == "queued"
    url = f"{server.ws_url}/v1/jobs/{target['id']}/stream?rate_hz=0"

    async def scenario() -> tuple[list[tuple[list[dict], dict]], list[dict], dict, dict]:
        sock = _never_reading_socket()
        sock.setblocking(False)
        await asyncio.get_running_loop().sock_connect(sock, ("127.0.0.1", server.port))
        # max_queue=1: the client library stops reading the socket after one message
        lazy = await websockets.connect(url, sock=sock, max_queue=1, open_timeout=10)
        connected = [asyncio.Event() for _ in range(N_READERS)]
        readers = [asyncio.create_task(read_stream(url, c)) for c in connected]
        await asyncio.wait_for(asyncio.gather(*(c.wait() for c in connected)), 30)
        await asyncio.sleep(0.5)  # accepted; the server subscribes right after accepting
        # all subscribed while the target is still queued behind the blocker
        assert http.get(f"/v1/jobs/{target['id']}").json()["status"] == "queued"

        # cancel the running blocker: its worker dies, the target gets the slot
        cancelled = http.delete(f"/v1/jobs/{blocker['id']}")
        assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
        results = await asyncio.wait_for(asyncio.gather(*readers), 120)
        # the job finished although one subscriber has not read a byte
        done = await asyncio.to_thread(h.wait_status, http, target["id"], h.TERMINAL, 30)
        lazy_frames, lazy_end = [], None
        async for raw in lazy:
            message = json.loads(raw)
            if message["type"] == "end":
                lazy_end = message
                break
            lazy_frames.append(message)
        await lazy.close()
        assert lazy_end is not None
        return results, lazy_frames, lazy_end, done

    results, lazy_frames, lazy_end, done = asyncio.run(scenario())
    h.assert_no_workers(blocker["id"])
    assert http.get(f"/v1/jobs/{blocker['id']}").json()["status"] == "cancelled"
    assert done["status"] == "succeeded", done

    replay = f"{server.ws_url}/v1/jobs/{target['id']}/stream?rate_hz=0"
    recorded, replay_end = asyncio.run(asyncio.wait_for(read_stream(replay), 60))
    total = len(recorded)
    assert total > 0 and replay_end["frames"] == total
    for frames, end in results:  # every reader got every frame, from the first
        assert [f["seq"] for f in frames] == [f["seq"] for f in recorded]
        assert end["status"] == "succeeded" and end["dropped"] == 0 and end["frames"] == total
    # the lazy subscriber lost only what its queue could not hold, and says how much
    assert lazy_end["frames"] + lazy_end["dropped"] == total
    assert lazy_end["frames"] == len(lazy_frames)
    seqs = [f["seq"] for f in lazy_frames]
    assert seqs == sorted(seqs) and seqs[-1] == recorded[-1]["seq"]
    print(
        f"\ne2e fan-out: {N_READERS} readers x {total} frames, never-reader got "
        f"{lazy_end['frames']} and dropped {lazy_end['dropped']}, "
        f"job wall time {wall_time_s(done):.2f} s"
    )


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_json_over_real_http_is_422(server, literal: str) -> None:  # type: ignore[no-untyped-def]
    body = f'{{"scenario": "horizontal8", "setup": "dynCLC", "duration_s": {literal}}}'
    response = httpx.post(
        f"{server.url}/v1/jobs",
        content=body,
        headers={"content-type": "application/json"},
        timeout=10,
    )
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == "application/json"
    assert response.json()["detail"][0]["field"] == "duration_s"


def test_body_limit_over_real_http_is_413(server) -> None:  # type: ignore[no-untyped-def]
    response = httpx.post(f"{server.url}/v1/jobs", content=b"{" + b" " * 100_000 + b"}", timeout=10)
    assert response.status_code == 413


def test_sigkill_and_restart_recovers(server_factory, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    server = server_factory(WMDS_MAX_WORKERS="1")
    http = httpx.Client(base_url=server.url, timeout=10)
    finished = http.post("/v1/jobs", json=h.SHORT_JOB).json()
    finished = h.wait_status(http, finished["id"], timeout_s=90)
    assert finished["status"] == "succeeded"
    artifacts = http.get(f"/v1/jobs/{finished['id']}/artifacts").json()
    response = http.post("/v1/jobs", json=h.LONG_JOB)
    assert response.status_code == 201, response.text
    running = response.json()
    h.wait_status(http, running["id"], ("running",), timeout_s=30)
    h.wait_until(lambda: h.worker_pids(running["id"]), 30, "the running job's worker")
    queued = http.post("/v1/jobs", json=h.SHORT_JOB).json()
    assert queued["status"] == "queued"

    server.kill()
    t_kill = time.monotonic()
    h.assert_no_workers(running["id"], timeout_s=10)  # the orphan noticed and died
    orphan_s = time.monotonic() - t_kill

    server.start()
    http = httpx.Client(base_url=server.url, timeout=10)
    failed = http.get(f"/v1/jobs/{running['id']}").json()
    assert failed["status"] == "failed"
    assert failed["error"] == "server restarted during run"
    after = h.wait_status(http, queued["id"], timeout_s=90)
    assert after["status"] == "succeeded", after
    assert http.get(f"/v1/jobs/{finished['id']}").json() == finished
    assert http.get(f"/v1/jobs/{finished['id']}/artifacts").json() == artifacts
    mcap = http.get(f"/v1/jobs/{finished['id']}/artifacts/run.mcap")
    listed = {a["name"]: a for a in artifacts["artifacts"]}["run.mcap"]
    assert hashlib.sha256(mcap.content).hexdigest() == listed["sha256"]
    # the failed job's partial recording still replays, then says why it failed
    url = f"{server.ws_url}/v1/jobs/{running['id']}/stream?rate_hz=0"
    _, end = asyncio.run(asyncio.wait_for(read_stream(url), 60))
    assert end["status"] == "failed" and end["error"] == "server restarted during run"
    print(f"\ne2e restart: orphan worker gone {orphan_s:.2f} s after SIGKILL; queued job ran")


def test_public_bind_without_key_is_refused(h: SimpleNamespace, tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = {"PYTHONPATH": str(h.ROOT), "PATH": "/usr/bin:/bin"}
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "api",
            "--host",
            "0.0.0.0",
            "--port",
            str(h.free_port()),
            "--data-dir",
            str(tmp_path / "d"),
        ],
        cwd=h.ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "WMDS_API_KEY" in result.stderr and "--insecure" in result.stderr
    assert not (tmp_path / "d").exists()


def test_api_key_over_real_http_and_websocket(server_factory) -> None:  # type: ignore[no-untyped-def]
    key = "e2e-Secret-123"
    server = server_factory(WMDS_API_KEY=key)
    assert httpx.get(f"{server.url}/healthz", timeout=10).status_code == 200
    assert httpx.get(f"{server.url}/v1/jobs", timeout=10).status_code == 401
    bad = httpx.get(f"{server.url}/v1/jobs", headers={"Authorization": "Bearer x"}, timeout=10)
    assert bad.status_code == 401
    good = httpx.get(f"{server.url}/v1/jobs", headers={"Authorization": f"Bearer {key}"})
    assert good.status_code == 200

    async def close_code(query: str) -> int | None:
        async with websockets.connect(
            f"{server.ws_url}/v1/jobs/none/stream{query}", open_timeout=10
        ) as ws:
            with pytest.raises(websockets.ConnectionClosed):
                await asyncio.wait_for(ws.recv(), 10)
            return ws.close_code

    assert asyncio.run(close_code("")) == 1008
    assert asyncio.run(close_code("?token=wrong")) == 1008
    assert asyncio.run(close_code(f"?token={key}")) == 4404  # past the key check
    server.stop()
    assert key not in server.log_path.read_text(), "the token leaked into the server log"
    assert "token=***" in server.log_path.read_text()
