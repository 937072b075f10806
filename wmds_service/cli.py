"""``wmds``: one command line for the whole product.

    wmds run --scenario NAME --setup SETUP [--set key=value ...] --out DIR
    wmds scenarios [--json]
    wmds setups
    wmds params
    wmds reproduce --out DIR
    wmds sweep ...            (see ``wmds sweep -h``)
    wmds bench [--json]
    wmds serve [--host H] [--port P] [--data-dir D] [--insecure]   (added by api.entry)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wmds_service.errors import InputError
from wmds_service.scenarios.base import ScenarioError


def parse_value(raw: str) -> Any:
    """A command-line value: int, else float, else the string itself."""
    raw = raw.strip()
    try:
        return int(raw)
    except ValueError:
        try:
            return float(raw)
        except ValueError:
            return raw


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``key=value`` pairs to a dict; values parse as numbers where they can."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise InputError("--set", f"expected key=value, got '{item}'")
        key, raw = item.split("=", 1)
        out[key.strip()] = parse_value(raw)
    return out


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


def _cmd_run(args: argparse.Namespace) -> int:
    from wmds_service.runner import prepare_job, prepare_trajectory_job, run_job, write_artifacts

    params = parse_set(args.set)
    if args.trajectory is not None:
        job, ref = prepare_trajectory_job(Path(args.trajectory), args.setup, args.duration,
                                          params)
        result, metrics = run_job(job, reference=ref, seed=args.seed)
    else:
        job = prepare_job(args.scenario, args.setup, args.duration, params)
        result, metrics = run_job(job, seed=args.seed)
    out = Path(args.out)
    write_artifacts(result, metrics, out, mcap=not args.no_mcap)
    print(summary_table(metrics))
    print(f"wrote {out}/metrics.json" + ("" if args.no_mcap else f", {out}/run.mcap") +
          ", plots")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from wmds_service.runner import list_scenarios

    items = list_scenarios()
    if args.json:
        print(json.dumps([{"name": s.name, "source": s.source, "description": s.description,
                           "duration_s": s.duration_s} for s in items], indent=2))
    else:
        for s in items:
            print(f"{s.name:22s} {s.source:12s} {s.duration_s:6.1f} s  {s.description}")
    return 0


def _cmd_setups(args: argparse.Namespace) -> int:
    from wmds_service.control.params import SETUPS

    for s in SETUPS.values():
        print(f"{s.name:7s} {s.description}")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from wmds_service.runner import parameter_keys

    print("\n".join(parameter_keys()))
    return 0


def build_parser(with_subparsers: bool = False) -> Any:
    """The ``wmds`` parser; with ``with_subparsers`` also the subparser group (for ``api``
    to add ``serve``)."""
    p = argparse.ArgumentParser(prog="wmds", description="WMDS simulation toolchain")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario with one control setup")
    src = r.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", help="scenario name (see `wmds scenarios`)")
    src.add_argument("--trajectory", help="uploaded trajectory file (CSV or MCAP)")
    r.add_argument("--setup", default="dynCLC", help="kinOLC, dynOLC, kinCLC, dynCLC")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="parameter override (see `wmds params`), repeatable")
    r.add_argument("--duration", type=float, default=None, help="run only the first N s")
    r.add_argument("--seed", type=int, default=0, help="traffic / noise seed")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--no-mcap", action="store_true", help="skip the MCAP log")
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser("scenarios", help="list the scenario library")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_scenarios)
    sub.add_parser("setups", help="list the control setups").set_defaults(func=_cmd_setups)
    sub.add_parser("params", help="list overridable parameter keys").set_defaults(
        func=_cmd_params)

    for extra in ("reproduce", "sweep", "bench", "scenarios_report", "tune"):
        try:
            module = __import__(f"wmds_service.cli_{extra}", fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name != f"wmds_service.cli_{extra}":
                raise
            continue
        module.register(sub)
    if with_subparsers:
        return p, sub
    return p


def dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; bad input exits with 2."""
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"wmds: error: {exc}", file=sys.stderr)
        return 2
    except ScenarioError as exc:  # e.g. SUMO failed on this scenario
        print(f"wmds: error: {exc}", file=sys.stderr)
        return 3


def main(argv: Sequence[str] | None = None) -> int:
    """The CLI without ``serve`` (the ``wmds`` console script is ``api.entry:main``)."""
    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
