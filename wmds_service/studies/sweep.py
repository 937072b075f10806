"""Parallel sweeps: grids of scenario x setup x parameter values in worker processes.

Each worker process runs one simulation at a time (libsumo allows one per process and holds
the GIL). Workers fork from a server process that has imported the stack and loaded the
compiled kernels once (:mod:`wmds_service.studies.worker_preload`), so they start ready. A job
that fails yields a row with its error and the others go on.
"""

from __future__ import annotations

import csv
import itertools
import json
import multiprocessing
import os
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HEADLINE = (
    ("errors", "ax", "rms"), ("errors", "ay", "rms"), ("errors", "yaw_acc", "rms"),
    ("errors", "ax", "p95_abs"), ("errors", "ay", "p95_abs"), ("errors", "yaw_acc", "p95_abs"),
    ("errors", "ay", "drift_per_min"), ("workspace", "max_distance_m"),
    ("workspace", "hull_area_m2"), ("actuators", "friction_utilization_max"),
    ("actuators", "power_peak_w"), ("actuators", "energy_j"),
    ("perception", "score"), ("simulated", "jerk_p99_abs"),
)


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepJob:
    """One run of a sweep."""

    scenario: str
    setup: str
    params: Mapping[str, Any] = field(default_factory=dict)
    duration_s: float | None = None
    out_dir: str | None = None  # where to write this run's metrics.json (None: nowhere)
    keep_signals: int = 0  # >0: return ref/sim signals decimated by this factor (reports)
    plots: bool = False  # also write the run's PNG plots into out_dir
    allow_tire_paths: bool = False  # tire.file may be a path (command line), not only shipped


def expand_grid(
    scenarios: Sequence[str], setups: Sequence[str], grid: Mapping[str, Sequence[Any]],
    *, fixed: Mapping[str, Any] | None = None, duration_s: float | None = None,
    out_root: Path | None = None, allow_tire_paths: bool = False,
) -> list[SweepJob]:
    """Every combination of scenario, setup and grid values (keys in ``grid`` order). A
    string value that is a path (``tire.file=/x/a.tir``) names its run folder by the file name."""
    keys = list(grid)
    jobs = []
    for sc, st, values in itertools.product(scenarios, setups,
                                            itertools.product(*(grid[k] for k in keys))):
        params = dict(fixed or {})
        params.update(zip(keys, values, strict=True))
        tag = "_".join(f"{k.split('.')[-1]}={_tag_value(v)}"
                       for k, v in zip(keys, values, strict=True))
        out = None
        if out_root is not None:
            out = str(out_root / "runs" / f"{sc}__{st}" / (tag or "default"))
        jobs.append(SweepJob(scenario=sc, setup=st, params=params, duration_s=duration_s,
                             out_dir=out, allow_tire_paths=allow_tire_paths))
    return jobs


def _tag_value(v: Any) -> str:
    """A grid value as part of a folder name: a path by its file name (no separators)."""
    if isinstance(v, str):
        return Path(v).name.replace(os.sep, "_") or "_"
    return str(v)


def headline(metrics: Mapping[str, Any]) -> dict[str, float]:
    """The headline numbers of a run's metrics, flattened to ``a.b.c`` keys."""
    out = {}
    for path in HEADLINE:
        v: Any = metrics
        for p in path:
            v = v[p]
        out[".".join(path)] = v
    return out


def run_one(job: SweepJob) -> dict[str, Any]:
    """Run one sweep job in this process; returns its row (inputs, metrics or error)."""
    from wmds_service.errors import InputError
    from wmds_service.outputs import write_metrics
    from wmds_service.runner import prepare_job, run_job

    row: dict[str, Any] = {"scenario": job.scenario, "setup": job.setup,
                           "params": dict(job.params), "pid": os.getpid()}
    try:
        cfg = prepare_job(job.scenario, job.setup, job.duration_s, job.params,
                          allow_tire_paths=job.allow_tire_paths)
        result, metrics = run_job(cfg)
    except (InputError, ValueError, RuntimeError) as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
        return row
    if job.out_dir is not None:
        out = Path(job.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if job.plots:
            from wmds_service.plots import write_plots

            write_plots(result, out)
        write_metrics(metrics, out)
    row["metrics"] = metrics
    if job.keep_signals > 0:
        k = job.keep_signals
        ref = result.reference
        n = result.n_steps
        sim = result.perceived()
        row["signals"] = {
            "t": result.t_s[::k].tolist(),
            "ax_ref": ref.ax_m_s2[:n:k].tolist(), "ay_ref": ref.ay_m_s2[:n:k].tolist(),
            "yaw_acc_ref": ref.yaw_acc_rad_s2[:n:k].tolist(),
            "ax": sim[0][::k].tolist(), "ay": sim[1][::k].tolist(),
            "yaw_acc": sim[2][::k].tolist(),
        }
    return row


def _pool_context() -> multiprocessing.context.BaseContext:
    """Worker start method: the warm fork server of :mod:`wmds_service.processes.warm` (each
    worker forks from a process with the simulation stack imported and the kernels loaded),
    the same that starts the service's job processes."""
    from wmds_service.processes.warm import warm_context

    return warm_context()


def run_sweep(
    jobs: Sequence[SweepJob], *, workers: int | None = None, progress: bool = True,
) -> list[dict[str, Any]]:
    """Run ``jobs`` in ``workers`` processes (default: CPU count); rows in job order."""
    workers = max(1, workers or os.cpu_count() or 1)
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="sweep")

    lock = threading.Lock()

    def done(i: int, row: dict[str, Any]) -> None:  # called from two threads
        with lock:
            rows[i] = row
            if bar is not None:
                bar.update(1)

    if workers == 1:
        for i, job in enumerate(jobs):
            done(i, run_one(job))
    else:
        _run_parallel(jobs, workers, done)
    if bar is not None:
        bar.close()
    return [r for r in rows if r is not None]


def _run_parallel(
    jobs: Sequence[SweepJob], workers: int, done: Callable[[int, dict[str, Any]], None],
) -> None:
    """Run ``jobs`` on a pool of ``workers`` processes, fed by a thread.

    Until the pool has finished its first job (the fork server first imports the stack and
    loads the kernels, about 0.5 s), this process takes jobs from the same queue and runs
    them itself, so the cores do not wait for the server; it stops at the first pool result.
    If the pool cannot start or breaks, this process runs whatever is left.
    """
    lock = threading.Lock()
    next_job = [0]
    ready = threading.Event()

    def take() -> int | None:
        with lock:
            i = next_job[0]
            if i >= len(jobs):
                return None
            next_job[0] = i + 1
            return i

    def failed(i: int, exc: BaseException) -> dict[str, Any]:
        return {"scenario": jobs[i].scenario, "setup": jobs[i].setup,
                "params": dict(jobs[i].params), "error": f"worker failed: {exc!r}"}

    def feed() -> None:
        inflight: dict[Future[dict[str, Any]], int] = {}
        try:
            with ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context()) as pool:
                while True:
                    while len(inflight) < 2 * workers:  # the workers never wait for work
                        i = take()
                        if i is None:
                            break
                        inflight[pool.submit(run_one, jobs[i])] = i
                    if not inflight:
                        return
                    finished, _ = wait(inflight, return_when=FIRST_COMPLETED)
                    ready.set()
                    for fut in finished:
                        i = inflight.pop(fut)
                        try:
                            done(i, fut.result())
                        except Exception as exc:  # a crashed worker fails only its job
                            done(i, failed(i, exc))
        except Exception as exc:  # the pool broke: fail what it held, the caller goes on
            for i in inflight.values():
                done(i, failed(i, exc))

    feeder = threading.Thread(target=feed, name="wmds-sweep-feeder", daemon=True)
    feeder.start()
    while not ready.is_set() or not feeder.is_alive():
        i = take()
        if i is None:
            break
        done(i, run_one(jobs[i]))
    feeder.join()


def write_summary(rows: Iterable[Mapping[str, Any]], out_dir: Path) -> tuple[Path, Path]:
    """``summary.json`` (rows with headline metrics) and ``summary.csv`` (one line per run)."""
    from wmds_service.outputs import atomic_write

    out_dir.mkdir(parents=True, exist_ok=True)
    flat = []
    for r in rows:
        line: dict[str, Any] = {"scenario": r["scenario"], "setup": r["setup"]}
        line.update({f"param.{k}": v for k, v in r["params"].items()})
        if "metrics" in r:
            line.update(headline(r["metrics"]))
            line["error"] = ""
        else:
            line["error"] = r.get("error", "")
        flat.append(line)
    cols: list[str] = []
    for line in flat:
        cols.extend(k for k in line if k not in cols)
    jpath = out_dir / "summary.json"
    with atomic_write(jpath) as fh:
        json.dump(flat, fh, indent=2)
    cpath = out_dir / "summary.csv"
    with atomic_write(cpath) as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(flat)
    return jpath, cpath

