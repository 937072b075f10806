"""``wmds tire-study``: a suite's scenarios with each tire, ranked
(:mod:`wmds_service.studies.tire_study`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from wmds_service.cli.command import Command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tire", action="append", default=[], metavar="FILE",
                   help="tire file (repeatable): a shipped name (wmds_pac2002.tir, "
                        "MagicFormula61_Parameters.tir, ...) or a path; default: every "
                        "shipped tire")
    p.add_argument("--suite", default="paper",
                   help="shipped suite (paper, urban) or a suite file (default: paper)")
    p.add_argument("--duration", type=float, default=None,
                   help="run at most N s of each case")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter of every run (repeatable), e.g. solver.dt_s=0.00025")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    p.add_argument("--out", required=True, help="output folder")


def run(args: argparse.Namespace) -> int:
    from wmds_service.cli.command import parse_set
    from wmds_service.errors import InputError
    from wmds_service.studies.tire_study import tire_study

    if args.duration is not None and not args.duration > 0.0:
        raise InputError("--duration", f"must be > 0 s, got {args.duration}")
    out = Path(args.out)
    doc = tire_study(args.suite, args.tire, out, duration_s=args.duration,
                     workers=args.workers, fixed=parse_set(args.set))
    for s in doc["ranking"]:
        score = s["perception_score_mean"]
        print(f"{s['rank']}. {s['tire']}: stops working in {s['stops_working']} of "
              f"{s['runs']} cases, mean perception score "
              f"{'-' if score is None else f'{score:.2f}'}")
    print(f"wrote {out}/report.md, tire_study.json, scores.png, friction.png, energy.png")
    return 0


COMMAND = Command(name="tire-study", help="run a suite's scenarios with each tire, rank tires",
                  add_arguments=add_arguments, run=run)
