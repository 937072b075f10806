"""A real Dask cluster on loopback for the tests: ``python -m dask scheduler`` and N ``python
-m dask worker`` processes (nanny, one thread each, warmed by the worker preload), on random free
ports, each worker in its own working directory (no shared folder with the caller).

Not a test module: the test files load it by path (import mode is importlib).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PRELOAD = "wmds_service.studies.worker_preload"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class DaskCluster:
    """Scheduler and workers as process groups under ``base``; :meth:`stop` ends them all."""

    def __init__(self, base: Path, n_workers: int = 2) -> None:
        self.base = base
        self.n_workers = n_workers
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs: list[subprocess.Popen[bytes]] = []

    def _env(self, data_dir: Path) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        env["WMDS_DATA_DIR"] = str(data_dir)
        env.pop("WMDS_DASK_SCHEDULER", None)
        return env

    def _start(self, args: list[str], cwd: Path, name: str) -> subprocess.Popen[bytes]:
        cwd.mkdir(parents=True, exist_ok=True)
        log = (self.base / f"{name}.log").open("ab")
        proc = subprocess.Popen([sys.executable, "-m", "dask", *args], cwd=cwd,
                                env=self._env(cwd / "data"), stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def start(self, timeout_s: float = 180.0) -> DaskCluster:
        self._start(["scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                     "--no-dashboard"], self.base / "scheduler", "scheduler")
        for i in range(self.n_workers):
            self._start(["worker", self.address, "--host", "127.0.0.1", "--nthreads", "1",
                         "--nworkers", "1", "--name", f"w{i}", "--no-dashboard",
                         "--preload", PRELOAD, "--local-directory", "dask-tmp"],
                        self.base / f"worker{i}", f"worker{i}")
        from distributed import Client

        with Client(self.address, timeout=timeout_s) as client:
            client.wait_for_workers(self.n_workers, timeout=timeout_s)
        return self

    def log(self) -> str:
        return "\n".join(f"--- {p.name}\n" + p.read_text(errors="replace")[-3000:]
                         for p in sorted(self.base.glob("*.log")))

    def stop(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        deadline = time.monotonic() + 15
        for proc in reversed(self.procs):
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)
