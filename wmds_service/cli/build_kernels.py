"""``wmds build-kernels``: compile the kernels ahead of time (:mod:`wmds_service.kernels`)."""

from __future__ import annotations

import argparse
import json

from wmds_service.cli.command import Command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument("--check", action="store_true",
                   help="only say whether the module is built and current (exit 1 if not)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from wmds_service import kernels

    if args.check:
        directory, why = kernels.module_state()
        report = {"directory": str(directory), "current": why is None, "reason": why or ""}
        print(json.dumps(report) if args.json else
              f"kernels in {directory}: " + ("current" if why is None else why))
        return 0 if why is None else 1
    try:
        report = kernels.build(force=args.force)
    except RuntimeError as exc:
        print(f"wmds build-kernels: {exc}")
        return 1
    if args.json:
        print(json.dumps(report))
    elif report["built"]:
        print(f"built {report['signatures']} signatures of {report['kernels']} kernels in "
              f"{report['directory']} (jobs {report['jobs_s']} s, compile "
              f"{report['compile_s']} s; was: {report['reason']})")
    else:
        print(f"kernels in {report['directory']}: up to date")
    return 0


COMMAND = Command(name="build-kernels",
                  help="compile the kernels ahead of time (a run then starts without numba)",
                  add_arguments=add_arguments, run=run)
