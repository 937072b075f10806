"""Dask targets of issue #13, measured on a real loopback cluster started here.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_dask.py sweep [--runs 64] [--duration 60]
    PYTHONPATH=. .venv/bin/python benchmarks/bench_dask.py service [--jobs 12] [--duration 5]

``sweep``: a grid of ``--runs`` values of ``tire.cornering_stiffness_scale`` (horizontal8 x
dynCLC, ``--duration`` s each) on a cluster of 1 and of 2 workers (``dask scheduler`` +
``dask worker --nthreads 1 --preload wmds_service.studies.worker_preload``), timing only the
``run_on_client`` call (workers already up and warm); alternating, ``--repeats`` times.

``service``: ``python -m api`` with ``WMDS_DASK_SCHEDULER`` on a 2-worker cluster, ``--jobs``
jobs of horizontal8 x dynCLC x ``--duration`` s submitted at once; first submit -> last
succeeded. Then the same with local workers (``WMDS_MAX_WORKERS=2``) for comparison.

Results go to ``benchmarks/results/bench_dask_<mode>.json``. The machine has 2 cores shared
with other work: the figures are what it gave, side by side, not what the code can do.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env.pop("WMDS_DASK_SCHEDULER", None)
    return env


class Cluster:
    def __init__(self, base: Path, n_workers: int) -> None:
        self.base, self.n = base, n_workers
        self.address = f"tcp://127.0.0.1:{free_port()}"
        self.procs: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> Cluster:
        from distributed import Client

        port = self.address.rsplit(":", 1)[1]
        self._start(["scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], "s")
        for i in range(self.n):
            self._start(["worker", self.address, "--host", "127.0.0.1", "--nthreads", "1",
                         "--no-dashboard", "--preload", "wmds_service.studies.worker_preload"],
                        f"w{i}")
        with Client(self.address, timeout=120) as c:
            c.wait_for_workers(self.n, timeout=300)
        return self

    def _start(self, args: list[str], name: str) -> None:
        cwd = self.base / name
        cwd.mkdir(parents=True, exist_ok=True)
        log = (self.base / f"{name}.log").open("ab")
        self.procs.append(subprocess.Popen([sys.executable, "-m", "dask", *args], cwd=cwd,
                                           env=_env(), stdout=log, stderr=subprocess.STDOUT,
                                           start_new_session=True))

    def __exit__(self, *exc: object) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def bench_sweep(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np
    from distributed import Client

    from wmds_service.scaleout.sweep import run_on_client
    from wmds_service.studies.sweep import expand_grid

    values = [round(float(v), 4) for v in np.linspace(0.6, 1.4, args.runs)]
    jobs = expand_grid(["horizontal8"], ["dynCLC"], {"tire.cornering_stiffness_scale": values},
                       duration_s=args.duration)
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        clusters = {n: Cluster(Path(tmp) / f"c{n}", n) for n in (1, 2)}
        for c in clusters.values():
            c.__enter__()
        try:
            clients = {n: Client(c.address) for n, c in clusters.items()}
            for n, client in clients.items():  # warm-up: every worker ran one job
                run_on_client(client, jobs[:n], progress=False)
            for _ in range(args.repeats):
                for n, client in clients.items():
                    t0 = time.perf_counter()
                    rows = run_on_client(client, jobs, progress=False)
                    walls[n].append(time.perf_counter() - t0)
                    assert all("error" not in r for r in rows), rows
                    print(f"{n} worker(s): {walls[n][-1]:.2f} s", flush=True)
            for client in clients.values():
                client.close()
        finally:
            for c in clusters.values():
                c.__exit__()
    best = {n: min(w) for n, w in walls.items()}
    med = {n: float(np.median(w)) for n, w in walls.items()}
    return {"runs": args.runs, "duration_s": args.duration, "wall_s": walls,
            "speedup_best": best[1] / best[2], "speedup_median": med[1] / med[2]}


def _service(env_extra: dict[str, str], n_jobs: int, duration: float, base: Path) -> float:
    import httpx

    port = free_port()
    env = _env()
    env.pop("WMDS_API_KEY", None)
    env.update(env_extra)
    log = (base / "server.log").open("ab")
    proc = subprocess.Popen([sys.executable, "-m", "api", "--port", str(port), "--data-dir",
                             str(base / "data")], cwd=base, env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError((base / "server.log").read_text()[-2000:])
            time.sleep(0.1)
        http = httpx.Client(base_url=url, timeout=30)
        body = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": duration}
        http.post("/v1/jobs", json=body)  # warm-up job (first numba load, first connect)
        while http.get("/healthz").json()["running"] or http.get("/healthz").json()["queued"]:
            time.sleep(0.1)
        t0 = time.perf_counter()
        ids = [http.post("/v1/jobs", json=body).json()["id"] for _ in range(n_jobs)]
        pending = set(ids)
        while pending:
            for job_id in list(pending):
                status = http.get(f"/v1/jobs/{job_id}").json()["status"]
                if status in ("failed", "cancelled"):
                    raise RuntimeError(http.get(f"/v1/jobs/{job_id}").text + "\nserver log:\n"
                                       + (base / "server.log").read_text()[-4000:])
                if status == "succeeded":
                    pending.discard(job_id)
            time.sleep(0.02)
        return time.perf_counter() - t0
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(30)


def bench_service(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {"jobs": args.jobs, "duration_s": args.duration}
    with tempfile.TemporaryDirectory() as tmp:
        with Cluster(Path(tmp) / "cluster", 2) as cluster:
            base = Path(tmp) / "dask"
            base.mkdir()
            out["dask_2_workers_s"] = _service(
                {"WMDS_DASK_SCHEDULER": cluster.address, "WMDS_MAX_WORKERS": "4"},
                args.jobs, args.duration, base)
            print(f"dask, 2 workers: {out['dask_2_workers_s']:.2f} s", flush=True)
        base = Path(tmp) / "local"
        base.mkdir()
        out["local_2_workers_s"] = _service({"WMDS_MAX_WORKERS": "2"}, args.jobs, args.duration,
                                            base)
        print(f"local, 2 workers: {out['local_2_workers_s']:.2f} s", flush=True)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mode", choices=["sweep", "service"])
    p.add_argument("--runs", type=int, default=64)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--jobs", type=int, default=12)
    args = p.parse_args()
    if args.duration is None:
        args.duration = 60.0 if args.mode == "sweep" else 5.0
    result = bench_sweep(args) if args.mode == "sweep" else bench_service(args)
    result.update({"machine": platform.node(), "cpus": os.cpu_count(),
                   "loadavg_at_end": os.getloadavg(), "when": time.strftime("%FT%TZ",
                                                                             time.gmtime())})
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"bench_dask_{args.mode}.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
