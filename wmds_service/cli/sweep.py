"""``wmds sweep``: a grid over scenarios x setups x parameter values, in parallel
(:mod:`wmds_service.studies.sweep`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from wmds_service.cli.command import Command, parse_grid


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", required=True, help="comma-separated scenario names")
    p.add_argument("--setup", default="dynCLC", help="comma-separated setups")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="grid axis (repeatable), e.g. tire.cornering_stiffness_scale=0.6,1 or "
                        "tire.file=a.tir,b.tir")
    p.add_argument("--duration", type=float, default=None, help="run only the first N s")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT|local:N",
                   help="run on a Dask cluster: a running scheduler, or local:N for a "
                   "LocalCluster of N processes (needs wmds[dask]); default: this machine's pool")
    p.add_argument("--out", required=True, help="output folder")


def run(args: argparse.Namespace) -> int:
    from wmds_service.runner import validate_job
    from wmds_service.studies.sweep import expand_grid, run_sweep, write_summary

    out = Path(args.out)
    grid = parse_grid(args.set)
    jobs = expand_grid(args.scenario.split(","), args.setup.split(","), grid,
                       duration_s=args.duration, out_root=out, allow_tire_paths=True)
    for job in jobs:  # fail fast on names and keys, before starting workers
        validate_job(job.scenario, job.setup, job.duration_s, job.params, allow_tire_paths=True)
    if args.scheduler is not None:
        from wmds_service.scaleout.cluster import parse_scheduler, require_distributed

        parse_scheduler(args.scheduler)
        require_distributed()
    t0 = time.perf_counter()
    try:
        if args.scheduler is not None:
            from wmds_service.scaleout.sweep import run_sweep_on_dask

            rows = run_sweep_on_dask(jobs, args.scheduler)
        else:
            rows = run_sweep(jobs, workers=args.workers)
    except RuntimeError as exc:  # ClusterUnreachable: no scheduler answered
        print(f"wmds sweep: {exc}", file=sys.stderr)
        return 3
    wall = time.perf_counter() - t0
    jpath, cpath = write_summary(rows, out)
    failed = [r for r in rows if "error" in r]
    print(f"{len(rows)} runs in {wall:.1f} s ({len(rows) / wall:.2f} runs/s), "
          f"{len(failed)} failed; wrote {cpath} and {jpath}")
    for r in failed:
        print(f"  FAILED {r['scenario']} {r['setup']} {r['params']}: {r['error']}")
    return 1 if failed else 0


COMMAND = Command(name="sweep", help="grid of scenarios x setups x parameter values",
                  add_arguments=add_arguments, run=run)
