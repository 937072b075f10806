"""``wmds reproduce``: the paper's comparison, measured (:mod:`wmds_service.studies.reproduce`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wmds_service.cli.command import Command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")


def run(args: argparse.Namespace) -> int:
    from wmds_service.studies.reproduce import reproduce

    res = reproduce(Path(args.out), workers=args.workers)
    print(res["table"])
    print()
    for f in res["report"]["findings"]:
        print(f"{'reproduced    ' if f['reproduced'] else 'NOT reproduced'}  {f['id']}")
    print(f"wrote {args.out}/report.json, report.md and figures")
    return 0


COMMAND = Command(name="reproduce", help="reproduce the paper's setup comparison (§4)",
                  add_arguments=add_arguments, run=run)
