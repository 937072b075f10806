"""Running a suite's cases: locally on the sweep pool, or as jobs of a running ``wmds serve``.

Both return one :class:`CaseRun` per case, in suite order, with the run's ``metrics.json``
document and its signals (reference and perceived ax, ay, yaw acceleration every 20 steps:
locally the sweep's kept signals, on a server the frames of the job's WebSocket stream), or the
reason it could not run (an infrastructure failure, exit code 3).
"""

from __future__ import annotations

import json
import os
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wmds_service.regress.suite import Case, Suite

SIGNAL_EVERY = 20  # simulation steps per kept sample: the service's frame spacing
SIGNAL_NAMES = ("t", "ax_ref", "ay_ref", "yaw_acc_ref", "ax", "ay", "yaw_acc")
HTTP_TIMEOUT_S = 30.0
STREAM_IDLE_TIMEOUT_S = 600.0  # no message for this long: the job is taken as lost
QUEUE_FULL_RETRY_S = 1.0


class InfrastructureError(RuntimeError):
    """A case or the suite could not be run: exit code 3. ``fatal``: no later case can run
    either (server unreachable, key refused), so the run stops."""

    def __init__(self, message: str, *, fatal: bool = False) -> None:
        super().__init__(message)
        self.fatal = fatal


@dataclass(slots=True)
class CaseRun:
    case: Case
    metrics: dict[str, Any] | None = None
    signals: dict[str, list[float]] | None = None
    error: str | None = None  # why the case did not run
    wall_s: float | None = None  # the case's own wall time (server runs; None on the pool)
    job_id: str | None = None
    out_dir: Path | None = None


def case_dir(report_dir: Path, case: Case) -> Path:
    """A case's folder under the report: its name with '/' as '__'."""
    return report_dir / "runs" / case.name.replace("/", "__")


def run_local(suite: Suite, *, workers: int | None = None, report_dir: Path | None = None,
              progress: bool = False, scheduler: str | None = None) -> list[CaseRun]:
    """Run every case in this machine's sweep pool (``workers`` processes, default: all
    cores), or with ``scheduler`` on that Dask cluster; uploaded-trajectory cases run in this
    process after the pool. An unreachable scheduler raises :class:`InfrastructureError`."""
    from wmds_service.studies.sweep import SweepJob, run_sweep

    runs = [CaseRun(case=c) for c in suite.cases]
    pool_idx = [i for i, c in enumerate(suite.cases) if c.scenario is not None]
    jobs = []
    for i in pool_idx:
        c = suite.cases[i]
        out = case_dir(report_dir, c) if report_dir is not None else None
        runs[i].out_dir = out
        assert c.scenario is not None
        jobs.append(SweepJob(scenario=c.scenario, setup=c.setup, params=dict(c.params),
                             duration_s=c.duration_s, keep_signals=SIGNAL_EVERY,
                             allow_tire_paths=True,
                             out_dir=None if out is None else str(out)))
    try:
        if not jobs:
            rows = []
        elif scheduler is not None:
            from wmds_service.scaleout.sweep import run_sweep_on_dask

            rows = run_sweep_on_dask(jobs, scheduler, progress=progress)
        else:
            rows = run_sweep(jobs, workers=workers, progress=progress)
    except RuntimeError as exc:  # ClusterUnreachable
        raise InfrastructureError(str(exc), fatal=True) from exc
    for i, row in zip(pool_idx, rows, strict=True):
        r = runs[i]
        if "error" in row:
            r.error = str(row["error"])
        else:
            r.metrics = row["metrics"]
            r.signals = {k: list(map(float, row["signals"][k])) for k in SIGNAL_NAMES}
    for i, c in enumerate(suite.cases):
        if c.trajectory is not None:
            _run_trajectory(runs[i], report_dir)
    return runs


def _run_trajectory(r: CaseRun, report_dir: Path | None) -> None:
    from wmds_service.outputs import write_metrics
    from wmds_service.runner import prepare_trajectory_job, run_job

    c = r.case
    assert c.trajectory is not None
    t0 = time.monotonic()
    try:
        job, ref = prepare_trajectory_job(c.trajectory, c.setup, c.duration_s, c.params,
                                          allow_tire_paths=True)
        result, metrics = run_job(job, reference=ref)
    except (ValueError, RuntimeError, OSError) as exc:
        r.error = f"{type(exc).__name__}: {exc}"
        return
    r.wall_s = time.monotonic() - t0
    r.metrics = metrics
    k, n = SIGNAL_EVERY, result.n_steps
    sim = result.perceived()
    r.signals = {"t": result.t_s[::k].tolist(), "ax_ref": ref.ax_m_s2[:n:k].tolist(),
                 "ay_ref": ref.ay_m_s2[:n:k].tolist(),
                 "yaw_acc_ref": ref.yaw_acc_rad_s2[:n:k].tolist(),
                 "ax": sim[0][::k].tolist(), "ay": sim[1][::k].tolist(),
                 "yaw_acc": sim[2][::k].tolist()}
    if report_dir is not None:
        r.out_dir = case_dir(report_dir, c)
        r.out_dir.mkdir(parents=True, exist_ok=True)
        write_metrics(metrics, r.out_dir)


# ---------------------------------------------------------------------------------------------
# a running ``wmds serve``


def _loopback(url: str) -> bool:
    host = urllib.parse.urlsplit(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "::1")


class ServerClient:
    """The REST and WebSocket calls regress makes, with ``Authorization: Bearer <key>``.

    Loopback URLs bypass any proxy of the environment."""

    def __init__(self, url: str, key: str | None) -> None:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise InfrastructureError(f"--server {url!r}: expected http://HOST:PORT or "
                                      "https://HOST:PORT")
        self.url = url.rstrip("/")
        self.key = key
        handlers: list[urllib.request.BaseHandler] = []
        if _loopback(url):
            handlers.append(urllib.request.ProxyHandler({}))
        self._opener = urllib.request.build_opener(*handlers)

    def _headers(self) -> dict[str, str]:
        h = {"Accept": "application/json"}
        if self.key:
            h["Authorization"] = f"Bearer {self.key}"
        return h

    def request(self, method: str, path: str, body: Mapping[str, Any] | None = None,
                ) -> tuple[int, Any]:
        """(status, JSON body); a 401 or an unreachable server raises InfrastructureError."""
        data = None if body is None else json.dumps(body).encode()
        headers = self._headers()
        if data is not None:
            headers["Content-Type"] = "application/json"
        req = urllib.request.Request(self.url + path, data=data, method=method,
                                     headers=headers)
        try:
            with self._opener.open(req, timeout=HTTP_TIMEOUT_S) as resp:
                status, raw = resp.status, resp.read()
        except urllib.error.HTTPError as exc:
            status, raw = exc.code, exc.read()
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise InfrastructureError(f"server {self.url} unreachable: {reason}",
                                      fatal=True) from exc
        try:
            doc = json.loads(raw) if raw else None
        except ValueError:
            doc = raw.decode(errors="replace")[:200]
        if status == 401:
            detail = doc.get("detail", doc) if isinstance(doc, dict) else doc
            raise InfrastructureError(
                f"server {self.url} answered 401 Unauthorized ({detail}): set WMDS_API_KEY "
                "to the server's key", fatal=True)
        return status, doc

    def check(self) -> None:
        """The server answers its health check and accepts the key."""
        status, doc = self.request("GET", "/healthz")
        if status != 200:
            raise InfrastructureError(f"server {self.url}/healthz answered {status}: {doc}")
        status, doc = self.request("GET", "/v1/setups")
        if status != 200:
            raise InfrastructureError(f"server {self.url}/v1/setups answered {status}: {doc}")

    def stream(self, job_id: str, on_frame: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
        """Follow a job's WebSocket stream to its ``end`` message (returned)."""
        from websockets.exceptions import ConnectionClosed, InvalidStatus, WebSocketException
        from websockets.sync.client import connect

        base = "wss" + self.url[5:] if self.url.startswith("https") else "ws" + self.url[4:]
        uri = f"{base}/v1/jobs/{job_id}/stream?rate_hz=0&format=json"
        headers = {"Authorization": f"Bearer {self.key}"} if self.key else None
        kwargs: dict[str, Any] = {"additional_headers": headers, "max_size": None,
                                  "open_timeout": HTTP_TIMEOUT_S}
        if _loopback(self.url):
            kwargs["proxy"] = None
        try:
            with connect(uri, **kwargs) as ws:
                while True:
                    try:
                        raw = ws.recv(timeout=STREAM_IDLE_TIMEOUT_S)
                    except TimeoutError as exc:
                        raise InfrastructureError(
                            f"job {job_id}: no stream message for {STREAM_IDLE_TIMEOUT_S:g} s"
                        ) from exc
                    msg = json.loads(raw)
                    if msg.get("type") == "end":
                        return dict(msg)
                    if msg.get("type") == "frame":
                        on_frame(msg)
        except ConnectionClosed as exc:
            rcvd = exc.rcvd
            code = rcvd.code if rcvd is not None else None
            reason = rcvd.reason if rcvd is not None else ""
            if code == 1008:
                raise InfrastructureError(f"server {self.url} closed the stream of job "
                                          f"{job_id}: {reason} (1008): set WMDS_API_KEY",
                                          fatal=True) from exc
            raise InfrastructureError(f"stream of job {job_id} closed before its end "
                                      f"message (code {code}: {reason})") from exc
        except InvalidStatus as exc:
            raise InfrastructureError(f"stream of job {job_id}: server answered "
                                      f"{exc.response.status_code}") from exc
        except (WebSocketException, OSError) as exc:
            raise InfrastructureError(f"stream of job {job_id}: {exc}") from exc


def _job_body(c: Case) -> dict[str, Any]:
    body: dict[str, Any] = {"scenario": c.scenario, "setup": c.setup,
                            "params": {k: v if isinstance(v, str) else float(v)
                                       for k, v in c.params.items()}}
    if c.duration_s is not None:
        body["duration_s"] = c.duration_s
    return body


def _run_on_server(client: ServerClient, r: CaseRun, stop: threading.Event) -> None:
    c = r.case
    t0 = time.monotonic()
    status: int = 0
    doc: Any = None
    while True:
        if stop.is_set():
            r.error = "not run: an earlier case hit an infrastructure failure"
            return
        status, doc = client.request("POST", "/v1/jobs", _job_body(c))
        if status == 429:  # the server's queue is full: wait for a slot
            time.sleep(QUEUE_FULL_RETRY_S)
            continue
        break
    if status != 201 or not isinstance(doc, dict) or "id" not in doc:
        r.error = f"POST /v1/jobs answered {status}: {json.dumps(doc)[:300]}"
        return
    r.job_id = str(doc["id"])
    signals: dict[str, list[float]] = {k: [] for k in SIGNAL_NAMES}

    def on_frame(frame: Mapping[str, Any]) -> None:
        for k in SIGNAL_NAMES:
            signals[k].append(float(frame[k]))

    end = client.stream(r.job_id, on_frame)
    if end.get("status") != "succeeded":
        r.error = f"job {r.job_id} {end.get('status')}: {end.get('error')}"
        return
    if end.get("dropped"):  # the live stream lost frames: the recorded run has them all
        signals = {k: [] for k in SIGNAL_NAMES}
        client.stream(r.job_id, on_frame)
    status, metrics = client.request("GET", f"/v1/jobs/{r.job_id}/metrics")
    if status != 200 or not isinstance(metrics, dict):
        r.error = f"GET /v1/jobs/{r.job_id}/metrics answered {status}"
        return
    r.metrics = metrics
    r.signals = signals
    r.wall_s = time.monotonic() - t0


def run_server(suite: Suite, url: str, *, jobs: int | None = None,
               key: str | None = None) -> list[CaseRun]:
    """Run every case as a job of the server at ``url``, at most ``jobs`` at a time (default:
    the server's worker count). The key defaults to ``$WMDS_API_KEY``. An unreachable server
    or a refused key raises :class:`InfrastructureError` before or while running."""
    client = ServerClient(url, key if key is not None else os.environ.get("WMDS_API_KEY"))
    client.check()
    if jobs is None:
        _, health = client.request("GET", "/healthz")
        jobs = int(health.get("max_workers", 0) or 0) if isinstance(health, dict) else 0
        jobs = jobs or os.cpu_count() or 1
    runs = [CaseRun(case=c) for c in suite.cases]
    stop = threading.Event()
    fatal: list[InfrastructureError] = []

    def one(r: CaseRun) -> None:
        try:
            _run_on_server(client, r, stop)
        except InfrastructureError as exc:
            r.error = str(exc)
            if exc.fatal:
                fatal.append(exc)
                stop.set()

    with ThreadPoolExecutor(max_workers=max(1, jobs), thread_name_prefix="regress") as pool:
        list(pool.map(one, runs))
    if fatal:
        raise fatal[0]
    return runs
