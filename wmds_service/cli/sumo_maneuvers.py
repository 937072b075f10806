"""``wmds sumo-maneuvers``: the maneuvers every vehicle of a SUMO scenario makes."""

from __future__ import annotations

import argparse
import json

from wmds_service.cli.command import Command
from wmds_service.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", metavar="PATH.sumocfg", help="the SUMO configuration")
    p.add_argument("--json", action="store_true", help="one JSON list of rows")
    p.add_argument("--kind", default=None,
                   help="comma-separated kinds: right-turn,left-turn,u-turn,pull-out,stop")
    p.add_argument("--limit", type=int, default=None, help="at most N rows")
    p.add_argument("--seed", type=int, default=0, help="SUMO seed (as for `wmds run`)")


def run(args: argparse.Namespace) -> int:
    from wmds_service.scenarios.maneuvers import mine, parse_kinds

    kinds = parse_kinds(args.kind)
    if args.limit is not None and args.limit < 0:
        raise InputError("--limit", f"must be >= 0, got {args.limit}")
    rows = [m for m in mine(args.config, seed=args.seed) if m.kind in kinds]
    if args.limit is not None:
        rows = rows[:args.limit]
    if args.json:
        print(json.dumps([m.row() for m in rows], indent=1))
        return 0
    print(f"{'index':>6s} {'vehicle':14s} {'kind':10s} {'begin_s':>9s} {'end_s':>9s} "
          f"{'junction':14s} signalised")
    for m in rows:
        print(f"{m.index:6d} {m.vehicle:14s} {m.kind:10s} {m.begin_s:9.2f} {m.end_s:9.2f} "
              f"{m.junction:14s} {'yes' if m.signalised else 'no'}")
    return 0


COMMAND = Command(
    name="sumo-maneuvers", help="list the turns, stops and pull-outs of a SUMO scenario",
    add_arguments=add_arguments, run=run,
    description="Runs the scenario once (at the config's own step length, SUMO's default "
                "1 s if it sets none; ballistic update and seed set as for "
                "`wmds run --sumo-config`) and lists per vehicle its right and left turns, "
                "U-turns, pull-outs and stops with their time windows. The index is what "
                "`wmds run --sumo-config PATH --maneuver INDEX` takes.")
