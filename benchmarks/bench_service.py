"""Service throughput: N jobs submitted at once to a real ``wmds serve`` subprocess.

    .venv/bin/python benchmarks/bench_service.py [--jobs 12] [--duration 5] [--workers 2]
        [--tree DIR ...] [--repeats 2] [--no-warm-up] [--out results/bench_service.json]

For each source tree (default: this one; pass ``--tree /path/to/other/checkout`` several
times to compare), a server is started as ``python -m api --host 127.0.0.1 --port P
--data-dir D`` with ``WMDS_MAX_WORKERS=--workers`` and that tree first on ``PYTHONPATH``. Once
``/healthz`` answers, one job is run to the end (numba cache and fork server warm: what a
server that has run a job looks like; ``--no-warm-up`` skips it), then ``--jobs`` jobs of
``horizontal8`` x ``dynCLC`` x ``--duration`` s are submitted at once (one thread each) and
polled every 20 ms. Reported per repeat: first submit -> last job succeeded (s), per-job
queue and run spans from the job records, and the load average of the machine (the VM is
shared; compare trees measured side by side, alternating). Nothing here is a timed test.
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
import threading
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
TERMINAL = ("succeeded", "failed", "cancelled")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """A ``python -m api`` subprocess on 127.0.0.1 for one source tree."""

    def __init__(self, tree: Path, data_dir: Path, workers: int) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ)
        env.pop("WMDS_API_KEY", None)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tree), env.get("PYTHONPATH")]))
        env["WMDS_MAX_WORKERS"] = str(workers)
        self.log = data_dir.parent / f"{data_dir.name}-server.log"
        with self.log.open("ab") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "api", "--host", "127.0.0.1", "--port", str(self.port),
                 "--data-dir", str(data_dir)],
                cwd=tree, env=env, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log.read_text()[-2000:]}")
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError("server did not come up in 120 s")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)


def _wait_all(http: httpx.Client, ids: list[str], timeout_s: float) -> list[dict[str, Any]]:
    deadline = time.monotonic() + timeout_s
    done: dict[str, dict[str, Any]] = {}
    while len(done) < len(ids):
        if time.monotonic() > deadline:
            raise RuntimeError(f"{len(ids) - len(done)} jobs not finished in {timeout_s} s")
        for job_id in ids:
            if job_id not in done:
                body = http.get(f"/v1/jobs/{job_id}").json()
                if body["status"] in TERMINAL:
                    done[job_id] = body | {"seen_done_s": time.monotonic()}
        time.sleep(0.02)
    return [done[i] for i in ids]


def _one_batch(url: str, n: int, duration_s: float) -> dict[str, Any]:
    job = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": duration_s}
    ids: list[str | None] = [None] * n
    go = threading.Event()

    def submit(i: int) -> None:
        with httpx.Client(base_url=url, timeout=30) as c:
            go.wait()
            response = c.post("/v1/jobs", json=job)
            response.raise_for_status()
            ids[i] = response.json()["id"]

    threads = [threading.Thread(target=submit, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    t0 = time.monotonic()
    go.set()
    for t in threads:
        t.join()
    with httpx.Client(base_url=url, timeout=30) as http:
        bodies = _wait_all(http, [i for i in ids if i is not None], 600)
    statuses = [b["status"] for b in bodies]
    return {
        "first_submit_to_last_done_s": round(max(b["seen_done_s"] for b in bodies) - t0, 3),
        "succeeded": statuses.count("succeeded"),
        "errors": sorted({b.get("error") or "" for b in bodies} - {""}),
        "load_average": os.getloadavg(),
    }


def measure(tree: Path, args: argparse.Namespace) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="wmds-bench-service-") as tmp:
        t0 = time.monotonic()
        server = Server(tree, Path(tmp) / "data", args.workers)
        up_s = time.monotonic() - t0
        try:
            if not args.no_warm_up:
                _one_batch(server.url, 1, args.duration)
            batch = _one_batch(server.url, args.jobs, args.duration)
        finally:
            server.stop()
    return {"tree": str(tree), "server_up_s": round(up_s, 3), **batch}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, default=12)
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--tree", action="append", type=Path, default=None,
                   help="source tree to measure (repeatable; default: this one)")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--no-warm-up", action="store_true")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                   "bench_service.json")
    args = p.parse_args()
    trees = [t.resolve() for t in (args.tree or [ROOT])]
    rows = []
    for r in range(args.repeats):
        for tree in trees:  # alternate the trees: neighbours' load hits both alike
            row = measure(tree, args) | {"repeat": r}
            print(json.dumps(row), flush=True)
            rows.append(row)
    best = {str(t): min(x["first_submit_to_last_done_s"] for x in rows if x["tree"] == str(t))
            for t in trees}
    out = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "jobs": args.jobs, "duration_s": args.duration, "workers": args.workers,
        "warm_up_job": not args.no_warm_up, "machine": platform.platform(),
        "cpus": os.cpu_count(), "runs": rows, "best_s": best,
    }
    if len(trees) > 1:
        base = best[str(trees[-1])]
        out["speedup_vs_last_tree"] = {k: round(base / v, 2) for k, v in best.items()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({"best_s": best, **({"speedup_vs_last_tree": out["speedup_vs_last_tree"]}
                                        if len(trees) > 1 else {})}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
