"""Maneuver mining and one ego's reference on a generated city (issue #14 part 3).

    PYTHONPATH=. nice -n 19 .venv/bin/python benchmarks/bench_city.py [--iterations 500]
        [--vehicles 5000] [--duration 3600] [--step-length S] [--cpu 0]
        [--folder /tmp/wmds-city] [--json benchmarks/results/bench_city.json]

Generates the city with :func:`wmds_service.scenarios.sumo_generate.generate_city`
(netgenerate random network of ``--iterations`` growth steps with actuated traffic lights,
``--vehicles`` validated randomTrips/duarouter trips over ``--duration`` s; the config keeps
SUMO's default step length of 1 s unless ``--step-length`` writes one into it), then,
pinned to one CPU (``os.sched_setaffinity``; the SUMO children inherit it), measures:

* ``sumo_alone``: the ``sumo`` binary on the same config with the options every ``wmds`` run
  sets (ballistic update, seed 0), no TraCI: SUMO's own cost, and its trip statistics
  (whether the city flows: mean trip speed, waiting time, teleports);
* ``mining``: ``wmds_service.scenarios.maneuvers.mine_run`` (the SUMO load check and one full
  libsumo run in a child process, to the end of the scenario);
* ``reference``: one ego's reference (``SUMOCFG_SOURCE.reference``: the load check and a
  libsumo run from 0 up to the end of its window, then the smooth builder) for the
  signalised left turn that begins last among those whose vehicle departs at least 6 s
  before it and drives on 4 s after it (the ego that makes SUMO run furthest), with the lead-in
  and run-out of ``wmds run --maneuver``.

Every figure is wall time and CPU time (user and system) of this process and its children
(``resource.getrusage``; SUMO runs in children): on a shared machine the CPU time is what
one core spends. Targets: mining <= 60 s, reference <= 30 s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from wmds_service.scenarios import maneuvers as mining
from wmds_service.scenarios.path_reference import reference_quality
from wmds_service.scenarios.sumo_generate import generate_city
from wmds_service.scenarios.sumocfg_source import (
    SUMOCFG_PREFIX,
    SUMOCFG_SOURCE,
    ConfigRun,
    make_spec,
    sumo_command,
)

T = TypeVar("T")


def _cpu() -> tuple[float, float]:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + kids.ru_utime, me.ru_stime + kids.ru_stime


def timed(fn: Callable[[], T]) -> tuple[T, dict[str, float]]:
    """``fn()`` and its wall, user and system time (s), this process and its children."""
    u0, s0 = _cpu()
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    u1, s1 = _cpu()
    return out, {"wall_s": wall, "user_s": u1 - u0, "sys_s": s1 - s0,
                 "cpu_s": (u1 - u0) + (s1 - s0)}


def sumo_alone(config: Path) -> dict[str, Any]:
    """The ``sumo`` binary on the config with wmds's options; SUMO's trip statistics."""
    import sumo

    stats = config.parent / "sumo-alone-statistics.xml"
    cmd = sumo_command(config, 0, config.parent / "sumo-alone-errors.log")
    cmd[0] = str(Path(sumo.SUMO_HOME) / "bin" / "sumo")
    cmd += ["--statistic-output", str(stats), "--duration-log.statistics", "true"]
    env = dict(os.environ, SUMO_HOME=str(sumo.SUMO_HOME))
    proc, t = timed(lambda: subprocess.run(cmd, cwd=config.parent, env=env, check=True,
                                           capture_output=True, text=True))
    root = ET.parse(stats).getroot()
    out: dict[str, Any] = dict(t)
    for tag in ("vehicles", "teleports", "vehicleTripStatistics"):
        el = root.find(tag)
        if el is not None:
            out[tag] = {k: float(v) for k, v in el.attrib.items()}
    perf = root.find("performance")
    if perf is not None:
        out["sim_end_s"] = float(perf.get("end", "nan"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--iterations", type=int, default=500)
    ap.add_argument("--vehicles", type=int, default=5000)
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--step-length", type=float, default=None,
                    help="write this step length (s) into the config (default: none, "
                         "SUMO's 1 s)")
    ap.add_argument("--cpu", type=int, default=0, help="pin to this CPU (-1: do not pin)")
    ap.add_argument("--folder", default="/tmp/wmds-city")
    ap.add_argument("--no-sumo-alone", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    scn, gen = timed(lambda: generate_city(args.folder, iterations=args.iterations,
                                           vehicles=args.vehicles,
                                           duration_s=args.duration))
    if args.step_length is not None:
        text = scn.config.read_text().replace(
            '<time><begin value="0"/></time>',
            f'<time><begin value="0"/><step-length value="{args.step_length:g}"/></time>')
        scn.config.write_text(text)
    root = ET.parse(scn.net).getroot()
    junctions = [j for j in root.iter("junction") if j.get("type") != "internal"]
    n_tls = sum(j.get("type") in ("traffic_light", "traffic_light_right_on_red")
                for j in junctions)
    edges = [e for e in root.iter("edge") if e.get("function") != "internal"]
    n_veh = sum(1 for _ in ET.parse(scn.routes).getroot().iter("vehicle"))
    out: dict[str, Any] = {
        "config": str(scn.config), "junctions": len(junctions), "signalised_junctions": n_tls,
        "edges": len(edges), "lanes": sum(len(e.findall("lane")) for e in edges),
        "vehicles_in_routes": n_veh, "generate": gen, "cpu": args.cpu,
        "load_average_1min_at_start": os.getloadavg()[0],
        "targets": {"mining_cpu_s": 60.0, "reference_cpu_s": 30.0},
    }
    print(f"generated in {gen['wall_s']:.1f} s: {len(junctions)} junctions ({n_tls} "
          f"signalised), {len(edges)} edges, {n_veh} vehicles", flush=True)

    if not args.no_sumo_alone:
        out["sumo_alone"] = alone = sumo_alone(scn.config)
        trips = alone.get("vehicleTripStatistics", {})
        print(f"sumo alone: {alone['wall_s']:.1f} s wall, {alone['cpu_s']:.1f} s CPU; trips: "
              f"{trips.get('count', math.nan):.0f}, mean speed {trips.get('speed', math.nan):.2f}"
              f" m/s, waiting {trips.get('waitingTime', math.nan):.0f} s, time loss "
              f"{trips.get('timeLoss', math.nan):.0f} s, teleports "
              f"{alone.get('teleports', {}).get('total', math.nan):.0f}", flush=True)

    run, t_mine = timed(lambda: mining.mine_run(scn.config, seed=0))
    rows = run.rows
    kinds = Counter(m.kind for m in rows)
    sig_left = [m for m in rows if m.kind == "left-turn" and m.signalised]
    out["mining"] = {**t_mine, "steps": run.steps, "step_length_s": run.step_length_s,
                     "sim_end_s": run.end_s, "vehicles_departed": run.departed,
                     "vehicles_arrived": run.arrived, "teleports": run.teleports,
                     "maneuvers": dict(kinds), "signalised_left_turns": len(sig_left)}
    print(f"mining: {t_mine['wall_s']:.1f} s wall, {t_mine['cpu_s']:.1f} s CPU (user "
          f"{t_mine['user_s']:.1f} + sys {t_mine['sys_s']:.1f}); {run.steps} steps of "
          f"{run.step_length_s:g} s to t={run.end_s:g} s; {run.departed} vehicles departed, "
          f"{run.arrived} arrived, {run.teleports} teleports; {len(rows)} maneuvers "
          f"{dict(kinds)}", flush=True)

    pick = max((m for m in sig_left if m.begin_s - m.depart_s > 6.0
                and (math.isnan(m.arrival_s) or m.arrival_s - m.end_s > 4.0)),
               key=lambda m: m.begin_s)
    cfg_run = ConfigRun(str(scn.config), pick.vehicle, pick.begin_s - mining.LEAD_IN_S,
                        pick.end_s + mining.LEAD_OUT_S)
    ref, t_ref = timed(lambda: SUMOCFG_SOURCE.reference(
        make_spec(cfg_run)[len(SUMOCFG_PREFIX):], 0.001, seed=0))
    q = reference_quality(ref)
    out["reference"] = {**t_ref, "ego": pick.vehicle, "maneuver_index": pick.index,
                        "junction": pick.junction, "depart_s": pick.depart_s,
                        "window_s": [cfg_run.begin_s, cfg_run.end_s], "quality": q}
    print(f"reference of '{pick.vehicle}' (maneuver {pick.index}, departs "
          f"{pick.depart_s:g} s, window {cfg_run.begin_s:g}..{cfg_run.end_s:g} s): "
          f"{t_ref['wall_s']:.1f} s wall, {t_ref['cpu_s']:.1f} s CPU (user "
          f"{t_ref['user_s']:.1f} + sys {t_ref['sys_s']:.1f}); quality "
          f"{ {k: round(v, 2) for k, v in q.items()} }", flush=True)
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0 if t_mine["cpu_s"] <= 60.0 and t_ref["cpu_s"] <= 30.0 else 1


if __name__ == "__main__":
    sys.exit(main())
