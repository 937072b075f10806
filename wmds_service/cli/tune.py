"""``wmds tune``: grid search of the PI integral gains, the method behind the defaults
(:mod:`wmds_service.studies.tuning`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wmds_service.cli.command import Command, parse_floats


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (tune.json)")
    p.add_argument("--ki-a", default="4,8,16,32", help="comma-separated Ki for ax and ay [1/s]")
    p.add_argument("--ki-yaw", default="4,8,16", help="comma-separated Ki for yaw acc [1/s]")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")


def run(args: argparse.Namespace) -> int:
    from wmds_service.studies.tuning import tune

    ki_a = parse_floats("--ki-a", args.ki_a)
    ki_yaw = parse_floats("--ki-yaw", args.ki_yaw)
    res = tune(Path(args.out), ki_a=ki_a, ki_yaw=ki_yaw, workers=args.workers)
    print(f"{'Ki_a 1/s':>9s} {'Ki_yaw 1/s':>11s} {'objective m/s^2':>16s}")
    for r in res["ranking"]:
        print(f"{r['ki_a_1_s']:9g} {r['ki_yaw_1_s']:11g} {r['objective_m_s2']:16.4f}")
    b = res["best"]
    print(f"best: pi.ki_ax_1_s = pi.ki_ay_1_s = {b['ki_a_1_s']:g}, pi.ki_yaw_1_s = "
          f"{b['ki_yaw_1_s']:g}  (wrote {args.out}/tune.json)")
    return 0


COMMAND = Command(name="tune", help="grid-search the PI integral gains (paper Table 4 lost)",
                  add_arguments=add_arguments, run=run)
