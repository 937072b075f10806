"""``wmds bench``: real-time factor, compile time and µs per step of one run
(:mod:`wmds_service.studies.bench`)."""

from __future__ import annotations

import argparse
import json
import sys

from wmds_service.cli.command import Command, parse_set
from wmds_service.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--duration", type=float, default=None,
                   help="simulate only the first S seconds (default: the whole scenario)")
    p.add_argument("--scenario", default="horizontal8", help="scenario name")
    p.add_argument("--setup", default="dynCLC", help="kinOLC, dynOLC, kinCLC, dynCLC")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override (see `wmds params`), repeatable")
    p.add_argument("--repeats", type=int, default=3, help="timed repetitions (best is kept)")
    p.add_argument("--cpu", type=int, default=0, help="CPU to pin to (-1: no pinning)")
    p.add_argument("--no-cold", action="store_true",
                   help="skip the cold-compile / cache-load measurement in fresh processes")
    p.add_argument("--no-rss", action="store_true", help="skip the peak-RSS subprocess")
    p.add_argument("--no-plots", action="store_true", help="skip timing the plots")


def run(args: argparse.Namespace) -> int:
    """Run the bench and print the report (JSON with ``--json``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``wmds bench`` arguments.

    Returns
    -------
    int
        Exit status: 0 (a peak RSS over the limit is a warning on stderr, not a failure).
    """
    from wmds_service.studies.bench import format_report, run_bench

    if args.repeats < 1:
        raise InputError("--repeats", f"must be >= 1, got {args.repeats}")
    result = run_bench(
        args.scenario, args.setup, duration_s=args.duration, params=parse_set(args.set),
        repeats=args.repeats,
        cpu=None if args.cpu < 0 else args.cpu, cold=not args.no_cold, rss=not args.no_rss,
        plots=not args.no_plots)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    if result.get("peak_rss_ok") is False:
        print(f"wmds bench: warning: peak RSS {result['peak_rss_mb']:.0f} MB exceeds "
              f"{result['peak_rss_limit_mb']:.0f} MB", file=sys.stderr)
    return 0


COMMAND = Command(
    name="bench", help="time one run: real-time factor, compile, µs/step per component",
    description="Runs SETUP on SCENARIO pinned to one CPU and reports the real-time "
    "factor (compile excluded), the first-call compile/cache-load time, µs per step of "
    "tire, motion control, plant and the whole loop, and (not timed) metrics, MCAP, "
    "plots and the peak RSS of the run in a fresh process.",
    add_arguments=add_arguments, run=run)
