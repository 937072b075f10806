"""Sweep throughput on 1 vs 2 worker processes (``wmds_service.sweep.run_sweep``).

    .venv/bin/python benchmarks/bench_sweep.py [--runs 16] [--duration 60] [--workers 1,2]

The sweep is a grid over ``tire.cornering_stiffness_scale`` (``--runs`` values in 0.6..1.4) of
``horizontal8`` x ``dynCLC``, each run ``--duration`` s. The numba cache is warmed first (one
short run in this process), so workers only load from it. For each worker count the whole
``run_sweep`` call is timed (pool start-up included: what a user waits for; the first pool
also starts the fork server, which imports the stack and loads the kernels once), and the
start-up of a second pool is measured on its own (one 0.01 s job per worker) to give the
steady-state throughput too. Results go to ``benchmarks/results/bench_sweep.json``.
Not pinned: the point is to use several cores; the load average of the machine is recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.sweep import SweepJob, expand_grid, run_one, run_sweep

RESULTS = Path(__file__).resolve().parent / "results"
STEADY_MIN_RATIO = 3.0  # steady-state estimate only for sweeps >= 3x the pool start-up


def sweep_jobs(runs: int, duration_s: float) -> list[SweepJob]:
    """``runs`` jobs of horizontal8 x dynCLC over tire.cornering_stiffness_scale.

    Parameters
    ----------
    runs : int
        Number of grid values (0.6 .. 1.4, evenly spaced).
    duration_s : float
        Simulated seconds per job.

    Returns
    -------
    list of SweepJob
    """
    scales = [round(float(v), 4) for v in np.linspace(0.6, 1.4, runs)]
    return expand_grid(["horizontal8"], ["dynCLC"], {"tire.cornering_stiffness_scale": scales},
                       duration_s=duration_s)


def time_sweep(jobs: list[SweepJob], workers: int) -> tuple[float, int]:
    """Time one sweep.

    Parameters
    ----------
    jobs : list of SweepJob
    workers : int
        Worker processes (1: in this process).

    Returns
    -------
    wall_s, failed : float, int
        Wall time of ``run_sweep(jobs, workers=workers)`` [s] and the number of failed rows.
    """
    t0 = time.perf_counter()
    rows = run_sweep(jobs, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    return wall, sum(1 for r in rows if "error" in r)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    dict
        The results, also written as JSON to ``--out``.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16, help="jobs in the sweep")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s per job")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--out", default=str(RESULTS / "bench_sweep.json"), help="results file")
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]

    # warm the numba cache (compiles once if the kernel sources changed)
    t0 = time.perf_counter()
    run_one(SweepJob(scenario="horizontal8", setup="dynCLC", duration_s=0.01))
    warm_s = time.perf_counter() - t0

    jobs = sweep_jobs(args.runs, args.duration)
    load_before = os.getloadavg()
    res: dict[str, Any] = {}
    for w in counts:
        wall, failed = time_sweep(jobs, w)
        startup = 0.0
        if w > 1:  # a second pool's start-up: the fork server is up, so only the forks
            probe = [SweepJob(scenario="horizontal8", setup="dynCLC", duration_s=0.01)] * w
            startup, _ = time_sweep(probe, w)
        # the estimate only means something when the sweep is long against the start-up
        steady = len(jobs) / (wall - startup) if wall > STEADY_MIN_RATIO * startup else None
        res[str(w)] = {
            "wall_s": wall, "runs_per_s": len(jobs) / wall, "failed": failed,
            "pool_startup_s": startup, "runs_per_s_steady": steady,
        }
        note = ""
        if w > 1:
            note = (f" (pool start-up {startup:.2f} s; steady "
                    + ("n/a: sweep too short" if steady is None else f"{steady:.2f} runs/s") + ")")
        print(f"{w} worker(s): {len(jobs)} runs in {wall:.2f} s = {len(jobs) / wall:.2f} runs/s"
              + note + (f", {failed} FAILED" if failed else ""))
    out: dict[str, Any] = {
        "scenario": "horizontal8", "setup": "dynCLC", "runs": len(jobs),
        "duration_s": args.duration, "grid": "tire.cornering_stiffness_scale 0.6..1.4",
        "numba_warm_s": warm_s, "workers": res, "cpu_count": os.cpu_count(),
        "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
        "python": platform.python_version(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if "1" in res:
        for w in counts:
            if w > 1:
                out[f"speedup_{w}"] = res[str(w)]["runs_per_s"] / res["1"]["runs_per_s"]
                steady = res[str(w)]["runs_per_s_steady"]
                out[f"speedup_{w}_steady"] = (None if steady is None
                                              else steady / res["1"]["runs_per_s"])
                tail = ("" if steady is None
                        else f", {out[f'speedup_{w}_steady']:.2f}x steady state")
                print(f"speed-up {w} vs 1 worker: {out[f'speedup_{w}']:.2f}x end to end{tail} "
                      "(target >= 1.7x)")
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
