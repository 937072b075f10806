"""``wmds tune``: grid search of the PI integral gains (the method behind the defaults)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("tune", help="grid-search the PI integral gains (paper Table 4 lost)")
    p.add_argument("--out", required=True, help="output folder (tune.json)")
    p.add_argument("--ki-a", default="4,8,16,32", help="comma-separated Ki for ax and ay [1/s]")
    p.add_argument("--ki-yaw", default="4,8,16", help="comma-separated Ki for yaw acc [1/s]")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wmds_service.tuning import tune

    res = tune(Path(args.out), ki_a=[float(v) for v in args.ki_a.split(",")],
               ki_yaw=[float(v) for v in args.ki_yaw.split(",")], workers=args.workers)
    print(f"{'Ki_a 1/s':>9s} {'Ki_yaw 1/s':>11s} {'objective m/s^2':>16s}")
    for r in res["ranking"]:
        print(f"{r['ki_a_1_s']:9g} {r['ki_yaw_1_s']:11g} {r['objective_m_s2']:16.4f}")
    b = res["best"]
    print(f"best: pi.ki_ax_1_s = pi.ki_ay_1_s = {b['ki_a_1_s']:g}, pi.ki_yaw_1_s = "
          f"{b['ki_yaw_1_s']:g}  (wrote {args.out}/tune.json)")
    return 0
