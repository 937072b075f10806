"""Fixtures for the service tests: in-process clients, real server subprocesses, and the
bookkeeping that every worker process they start is gone afterwards."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace

import httpx
import pytest
from fastapi.testclient import TestClient

from api import Settings, create_app

ROOT = Path(__file__).resolve().parents[2]
WORKER_MODULE = b"wmds_service.jobs.worker"
WARM_SERVER_MARK = b"multiprocessing.forkserver"  # command line of a warm job process
TERMINAL = ("succeeded", "failed", "cancelled")

# A short real run: the paper's figure-eight at 7.1 m/s, cut to a few seconds.
SHORT_JOB = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": 3.0}
# A minute of the figure-eight at a 0.25 ms step (240 000 steps, an MCAP of 1.4 million
# messages): several seconds of wall time on any machine, so a test can act on it while it
# runs; always cancelled, killed or timed out.
LONG_JOB = {
    "scenario": "horizontal8",
    "setup": "kinOLC",
    "duration_s": 60.0,
    "params": {"solver.dt_s": 0.00025},
}


def worker_pids(marker: str) -> list[int]:
    """Live (non-zombie) worker processes of ``marker`` (a job id or a data folder): a
    ``python -m wmds_service.jobs.worker`` whose command line contains it, or a job process
    forked from the warm server whose working folder (the job's) contains it."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state == "Z":
            continue
        if WORKER_MODULE in cmdline and marker.encode() in cmdline:
            pids.append(int(entry.name))
        elif WARM_SERVER_MARK in cmdline:
            try:
                cwd = os.readlink(entry / "cwd")
            except OSError:
                continue
            if marker in cwd and "/jobs/" in cwd:
                pids.append(int(entry.name))
    return pids


def wait_until(predicate: Callable[[], object], timeout_s: float, what: str) -> object:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


def assert_no_workers(marker: str, timeout_s: float = 10.0) -> None:
    """Every worker process started under ``marker`` has exited."""
    wait_until(lambda: not worker_pids(marker), timeout_s, f"workers of {marker} to exit")


def free_port() -> int:
    """A currently free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def settings_for(data_dir: Path, **overrides: object) -> Settings:
    """Settings for a test: no API key from the environment, small limits."""
    values: dict[str, object] = {"data_dir": data_dir, "api_key": None, "max_workers": 2}
    values.update(overrides)
    return Settings(**values)  # type: ignore[arg-type]


class ClientFactory:
    """Started in-process clients (lifespan on) under one folder, closed together."""

    def __init__(self, base: Path) -> None:
        self.base = base
        self.clients: list[TestClient] = []

    def __call__(self, **overrides: object) -> TestClient:
        settings = settings_for(self.base / f"data{len(self.clients)}", **overrides)
        client = TestClient(create_app(settings))
        client.__enter__()
        self.clients.append(client)
        return client

    def close(self) -> None:
        for client in reversed(self.clients):
            client.__exit__(None, None, None)
        assert_no_workers(str(self.base))


@pytest.fixture
def make_client(tmp_path: Path) -> Iterator[ClientFactory]:
    """Factory of in-process clients closed after the test."""
    factory = ClientFactory(tmp_path)
    yield factory
    factory.close()


@pytest.fixture(scope="module")
def make_module_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ClientFactory]:
    """Factory of in-process clients closed after the module."""
    factory = ClientFactory(tmp_path_factory.mktemp("clients"))
    yield factory
    factory.close()


def wait_status(
    client: httpx.Client | TestClient,
    job_id: str,
    statuses: tuple[str, ...] = TERMINAL,
    timeout_s: float = 60.0,
) -> dict:
    """Poll ``GET /v1/jobs/{id}`` until the status is one of ``statuses``; the job body."""

    def poll() -> dict | None:
        body = client.get(f"/v1/jobs/{job_id}").json()
        return body if body["status"] in statuses else None

    return wait_until(poll, timeout_s, f"job {job_id} to reach {statuses}")  # type: ignore[return-value]


@pytest.fixture(scope="session")
def h() -> SimpleNamespace:
    """Helpers for the test modules (no test packages: import mode is importlib)."""
    return SimpleNamespace(
        wait_status=wait_status,
        wait_until=wait_until,
        worker_pids=worker_pids,
        assert_no_workers=assert_no_workers,
        free_port=free_port,
        ROOT=ROOT,
        SHORT_JOB=SHORT_JOB,
        LONG_JOB=LONG_JOB,
        TERMINAL=TERMINAL,
    )


class Server:
    """``python -m api`` on a free loopback port, in its own process group.

    Parameters
    ----------
    data_dir : Path
    env : dict
        Extra environment (``WMDS_MAX_WORKERS``, ``WMDS_API_KEY``, ...).
    """

    def __init__(self, data_dir: Path, env: dict[str, str]) -> None:
        self.data_dir = data_dir
        self.env = env
        self.proc: subprocess.Popen[bytes] | None = None
        self.port = 0
        self.log_path = data_dir.parent / f"{data_dir.name}-server.log"

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def start(self, timeout_s: float = 60.0) -> Server:
        self.port = free_port()
        env = dict(os.environ)
        env.pop("WMDS_API_KEY", None)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        env.update(self.env)
        with self.log_path.open("ab") as log:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "api",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                    "--data-dir",
                    str(self.data_dir),
                ],
                cwd=ROOT,
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                pytest.fail(f"server exited with {self.proc.returncode}:\n{self.log()}")
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop()
        pytest.fail(f"server did not come up in {timeout_s} s:\n{self.log()}")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-4000:]

    def kill(self) -> None:
        """SIGKILL the server process only (its workers must notice by themselves)."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        """SIGTERM, then SIGKILL of the server's process group after 15 s."""
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)


@pytest.fixture(scope="module")
def server_factory(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[..., Server]]:
    """Factory of started servers; all stopped at the end of the module, no worker left."""
    base = tmp_path_factory.mktemp("servers")
    servers: list[Server] = []

    def make(data_dir: Path | None = None, **env: str) -> Server:
        server = Server(data_dir or base / f"data{len(servers)}", env)
        servers.append(server)
        return server.start()

    yield make
    for server in reversed(servers):
        server.stop()
    assert_no_workers(str(base))
