"""``wmds run``: one scenario (or an uploaded trajectory) with one control setup."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wmds_service.cli.command import Command, parse_set
from wmds_service.errors import InputError
from wmds_service.startup import imports_uncollected

if TYPE_CHECKING:
    from wmds_service.plot_process import PlotProcess
    from wmds_service.scenarios.sumocfg_source import ConfigRun


def add_arguments(r: argparse.ArgumentParser) -> None:
    src = r.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", help="scenario name (see `wmds scenarios`)")
    src.add_argument("--trajectory", help="uploaded trajectory file (CSV or MCAP)")
    src.add_argument("--sumo-config", metavar="PATH.sumocfg",
                     help="a SUMO scenario of your own; needs --ego or --maneuver")
    r.add_argument("--ego", help="with --sumo-config: the vehicle id to drive")
    r.add_argument("--begin", type=float, default=None,
                   help="with --sumo-config: start of the window (simulation time, s; "
                        "default the ego's departure)")
    r.add_argument("--end", type=float, default=None,
                   help="with --sumo-config: end of the window (simulation time, s; "
                        "default the ego's arrival)")
    r.add_argument("--maneuver", type=int, default=None, metavar="INDEX",
                   help="with --sumo-config: run row INDEX of `wmds sumo-maneuvers` "
                        "(with a lead-in) instead of --ego/--begin/--end")
    r.add_argument("--setup", default="dynCLC", help="kinOLC, dynOLC, kinCLC, dynCLC")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override (see `wmds params`), repeatable")
    r.add_argument("--duration", type=float, default=None, help="run only the first N s")
    r.add_argument("--seed", type=int, default=0, help="traffic / noise seed")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--no-mcap", action="store_true", help="skip the MCAP log")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def summary_table(metrics: dict[str, Any]) -> str:
    """A short human-readable summary of one run's metrics."""
    lines = [
        f"scenario {metrics['scenario']}  setup {metrics['setup']}  "
        f"duration {metrics['duration_s']:.1f} s",
        f"{'axis':8s} {'unit':8s} {'rms':>8s} {'p95|e|':>8s} {'max|e|':>8s} "
        f"{'drift/min':>10s} {'lat ms':>7s}",
    ]
    for axis, e in metrics["errors"].items():
        lines.append(
            f"{axis:8s} {e['unit']:8s} {e['rms']:8.3f} {e['p95_abs']:8.3f} {e['max_abs']:8.3f} "
            f"{e['drift_per_min']:10.3f} {e['latency_ms']:7.0f}")
    w = metrics["workspace"]
    a = metrics["actuators"]
    lines.append(
        f"workspace: max distance {w['max_distance_m']:.1f} m, bbox {w['bbox_m'][0]:.1f} x "
        f"{w['bbox_m'][1]:.1f} m, hull {w['hull_area_m2']:.0f} m^2, "
        f"tilt {w['max_tilt_rad']:.3f} rad"
        + ("  EXCEEDS LIMIT" if w.get("exceeds_limit") else ""))
    lines.append(
        f"actuators: friction use max {a['friction_utilization_max']:.2f}, torque peak "
        f"{a['drive_torque_peak_nm']:.0f} N m, power peak {a['power_peak_w'] / 1000:.1f} kW, "
        f"energy {a['energy_j'] / 1000:.1f} kJ")
    return "\n".join(lines)


def sumo_config_run(args: argparse.Namespace) -> ConfigRun:
    """The ego and window of ``--sumo-config`` (from ``--ego/--begin/--end``, or from the
    mined maneuver ``--maneuver``)."""
    if args.maneuver is not None:
        if args.ego is not None or args.begin is not None or args.end is not None:
            raise InputError("--maneuver", "give either --maneuver or --ego/--begin/--end")
        from wmds_service.scenarios.maneuvers import maneuver_run

        return maneuver_run(args.sumo_config, args.maneuver, seed=args.seed)
    from wmds_service.scenarios.sumocfg_source import ConfigRun

    if args.ego is None:
        raise InputError("--ego", "--sumo-config needs --ego VEHICLE_ID (or --maneuver "
                         "INDEX, see `wmds sumo-maneuvers`)")
    return ConfigRun(args.sumo_config, args.ego, args.begin, args.end)


def run(args: argparse.Namespace) -> int:
    plotter = None
    if not args.no_plots:
        # forked now, before numpy, while this process is light and has no threads: the
        # child imports numpy and matplotlib during the run and draws while the MCAP is
        # written
        from wmds_service.plot_process import PlotProcess

        plotter = PlotProcess()
    try:
        return _run(args, plotter)
    finally:
        if plotter is not None:
            plotter.close()


def _run(args: argparse.Namespace, plotter: PlotProcess | None) -> int:
    with imports_uncollected():
        from wmds_service.runner import (
            prepare_job,
            prepare_trajectory_job,
            run_job,
            write_artifacts,
        )

    params = parse_set(args.set)
    if args.sumo_config is None:
        for flag in ("ego", "begin", "end", "maneuver"):
            if getattr(args, flag) is not None:
                raise InputError(f"--{flag}", "is used only with --sumo-config")
    if args.sumo_config is not None:
        from wmds_service.runner import prepare_sumo_config_job

        run_spec = sumo_config_run(args)
        job, ref = prepare_sumo_config_job(run_spec, args.setup, args.duration, params,
                                           seed=args.seed)
        print(ref.description.split("; ")[-1], file=sys.stderr)
        result, metrics = run_job(job, reference=ref, seed=args.seed)
    elif args.trajectory is not None:
        job, ref = prepare_trajectory_job(Path(args.trajectory), args.setup, args.duration,
                                          params, allow_tire_paths=True)
        result, metrics = run_job(job, reference=ref, seed=args.seed)
    else:
        job = prepare_job(args.scenario, args.setup, args.duration, params,
                          allow_tire_paths=True)
        result, metrics = run_job(job, seed=args.seed)
    out = Path(args.out)
    write_artifacts(result, metrics, out, mcap=not args.no_mcap, plots=not args.no_plots,
                    plotter=plotter)
    print(summary_table(metrics))
    print(f"wrote {out}/metrics.json" + ("" if args.no_mcap else f", {out}/run.mcap") +
          ("" if args.no_plots else ", plots"))
    return 0


COMMAND = Command(name="run", help="run one scenario with one control setup",
                  add_arguments=add_arguments, run=run)
