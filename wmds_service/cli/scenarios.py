"""``wmds scenarios``: the scenario library."""

from __future__ import annotations

import argparse
import json

from wmds_service.cli.command import Command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from wmds_service.runner import list_scenarios

    items = list_scenarios()
    if args.json:
        print(json.dumps([{"name": s.name, "source": s.source, "description": s.description,
                           "duration_s": s.duration_s} for s in items], indent=2))
    else:
        for s in items:
            print(f"{s.name:22s} {s.source:12s} {s.duration_s:6.1f} s  {s.description}")
    return 0


COMMAND = Command(name="scenarios", help="list the scenario library",
                  add_arguments=add_arguments, run=run)
