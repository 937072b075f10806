"""``wmds compare-cueing``: classical vs. model-predictive cueing per scenario
(:mod:`wmds_service.studies.compare_cueing`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wmds_service.cli.command import Command
from wmds_service.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--scenario", default=None,
                   help="comma-separated subset (default: every SUMO and highway-env scenario)")
    p.add_argument("--setup", default="dynCLC", help="kinOLC, dynOLC, kinCLC, dynCLC")
    p.add_argument("--limit", type=float, default=10.0,
                   help="hall radius in m (workspace.limit_m; default 10)")
    p.add_argument("--duration", type=float, default=None,
                   help="simulate only the first S seconds of each scenario")
    p.add_argument("--no-plots", action="store_true", help="table and JSON only")


def run(args: argparse.Namespace) -> int:
    from wmds_service.runner import validate_job
    from wmds_service.studies.compare_cueing import compare_cueing

    if not args.limit > 0:
        raise InputError("--limit", f"must be > 0, got {args.limit}")
    names = [s.strip() for s in args.scenario.split(",") if s.strip()] if args.scenario else None
    for name in names or []:
        validate_job(name, args.setup, args.duration, {"mca.mode": "mpc"})
    validate_job(names[0] if names else "standstill", args.setup, args.duration)
    res = compare_cueing(Path(args.out), names, setup=args.setup, limit_m=args.limit,
                         duration_s=args.duration, plots=not args.no_plots)
    print(res["table"])
    failed = [n for n, sc in res["scenarios"].items() if "error" in sc]
    print(f"wrote {args.out}/compare.md, compare.json" + ("" if args.no_plots else " and plots")
          + (f"; {len(failed)} scenarios failed" if failed else ""))
    return 1 if failed else 0


COMMAND = Command(name="compare-cueing",
                  help="classical vs. model-predictive cueing per scenario (table, plots)",
                  add_arguments=add_arguments, run=run)
