"""``wmds scenarios-report``: all scenarios x dynCLC (and kinOLC for contrast)
(:mod:`wmds_service.studies.scenarios_report`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wmds_service.cli.command import Command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--scenario", default=None, help="comma-separated subset (default: all)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")


def run(args: argparse.Namespace) -> int:
    from wmds_service.runner import validate_job
    from wmds_service.studies.scenarios_report import scenarios_report

    names = args.scenario.split(",") if args.scenario else None
    for name in names or []:
        validate_job(name, "dynCLC")
    res = scenarios_report(Path(args.out), scenarios=names, workers=args.workers)
    print(res["table"])
    failed = [r for r in res["rows"] if "error" in r]
    print(f"wrote {args.out}/scenarios.md, scenarios.json and workspace plots"
          + (f"; {len(failed)} runs failed" if failed else ""))
    return 1 if failed else 0


COMMAND = Command(name="scenarios-report",
                  help="errors and workspace of every scenario (dynCLC, kinOLC)",
                  add_arguments=add_arguments, run=run)
