"""Sweep throughput on 1 vs 2 worker processes (``wmds_service.studies.sweep.run_sweep``).

    .venv/bin/python benchmarks/bench_sweep.py [--runs 64] [--duration 60] [--workers 1,2]
                                               [--repeats 3]

The sweep is a grid over ``tire.cornering_stiffness_scale`` (``--runs`` values in 0.6..1.4) of
``horizontal8`` x ``dynCLC``, each run ``--duration`` s. Every measurement is a fresh Python
process that warms the numba cache (one short run), then times the whole ``run_sweep`` call:
pool start-up included, what a user waits for (with 2 workers the fork server starts, imports
the stack and loads the kernels while this process already runs jobs). The repeats alternate
the worker counts; the speed-up is given from the best and from the median wall times (the
machine is a VM whose neighbours take CPU time now and then). Not pinned: the point is to use
several cores. Results go to ``benchmarks/results/bench_sweep.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.studies.sweep import SweepJob, expand_grid

RESULTS = Path(__file__).resolve().parent / "results"
_CHILD = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from bench_sweep import sweep_jobs
from wmds_service.studies.sweep import SweepJob, run_one, run_sweep
run_one(SweepJob(scenario="horizontal8", setup="dynCLC", duration_s=0.01))  # warm the cache
jobs = sweep_jobs(int(sys.argv[2]), float(sys.argv[3]))
t0 = time.perf_counter()
rows = run_sweep(jobs, workers=int(sys.argv[4]), progress=False)
print(json.dumps({"wall_s": time.perf_counter() - t0,
                  "failed": sum(1 for r in rows if "error" in r)}))
"""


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


def time_sweep(runs: int, duration_s: float, workers: int) -> dict[str, Any]:
    """Time one sweep in a fresh process.

    Returns
    -------
    dict
        ``wall_s`` of the ``run_sweep`` call [s] and ``failed``, the number of failed rows.
    """
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(Path(__file__).resolve().parent), str(runs),
         str(duration_s), str(workers)],
        capture_output=True, text=True, check=True, timeout=3600)
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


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
    ap.add_argument("--runs", type=int, default=64, help="jobs in the sweep")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s per job")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeats", type=int, default=3, help="fresh-process sweeps per count")
    ap.add_argument("--out", default=str(RESULTS / "bench_sweep.json"), help="results file")
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]

    load_before = os.getloadavg()
    walls: dict[int, list[float]] = {w: [] for w in counts}
    failed = 0
    for _ in range(args.repeats):
        for w in counts:
            r = time_sweep(args.runs, args.duration, w)
            walls[w].append(r["wall_s"])
            failed += r["failed"]
    res: dict[str, Any] = {}
    for w in counts:
        best, median = min(walls[w]), float(np.median(walls[w]))
        res[str(w)] = {"wall_s": walls[w], "wall_s_best": best, "wall_s_median": median,
                       "runs_per_s_best": args.runs / best}
        print(f"{w} worker(s): {args.runs} runs in {best:.2f} s best, {median:.2f} s median "
              f"({args.runs / best:.2f} runs/s best; walls {np.round(walls[w], 2).tolist()})")
    out: dict[str, Any] = {
        "scenario": "horizontal8", "setup": "dynCLC", "runs": args.runs,
        "duration_s": args.duration, "grid": "tire.cornering_stiffness_scale 0.6..1.4",
        "repeats": args.repeats, "workers": res, "failed": failed, "cpu_count": os.cpu_count(),
        "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
        "python": platform.python_version(), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if 1 in walls:
        for w in counts:
            if w > 1:
                best = res["1"]["wall_s_best"] / res[str(w)]["wall_s_best"]
                median = res["1"]["wall_s_median"] / res[str(w)]["wall_s_median"]
                out[f"speedup_{w}"] = best
                out[f"speedup_{w}_median"] = median
                print(f"speed-up {w} vs 1 worker: {best:.2f}x (best walls), {median:.2f}x "
                      f"(median walls); target >= 1.7x")
    if failed:
        print(f"{failed} runs FAILED")
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
