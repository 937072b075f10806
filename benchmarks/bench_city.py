"""Maneuver mining and one ego's reference on a generated city (issue #14 part 3).

    PYTHONPATH=. .venv/bin/python benchmarks/bench_city.py [--size 500] [--end 1000]
        [--period 0.2] [--cpu 0] [--folder /tmp/wmds-city] [--json results/bench_city.json]

Generates (``wmds_service.scenarios.sumo_generate``) a random network with ``netgenerate
--rand`` (``--size`` growth iterations, traffic lights where netconvert guesses them,
teleports on as in SUMO's defaults) and ``end / period`` random trips (randomTrips.py +
duarouter), then, pinned to one CPU (``os.sched_setaffinity``; the libsumo child inherits
it), times:

* ``mining_s``: ``wmds_service.scenarios.maneuvers.mine`` (the SUMO load check and one full
  run in a child process), the whole scenario to its end;
* ``reference_s``: one ego's reference (``SUMOCFG_SOURCE.reference``, the load check and a
  run up to the end of its window) for the first signalised left turn departing after
  ``end / 2``, with the lead-in and run-out of ``wmds run --maneuver``.

Wall time and the CPU time of the SUMO child processes (``RUSAGE_CHILDREN``; what one
core spends when the machine is shared) are both recorded. Targets: mining <= 60 s,
reference <= 30 s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

from wmds_service.scenarios import maneuvers as mining
from wmds_service.scenarios.path_reference import reference_quality
from wmds_service.scenarios.sumo_generate import generate_scenario
from wmds_service.scenarios.sumocfg_source import (
    SUMOCFG_PREFIX,
    SUMOCFG_SOURCE,
    ConfigRun,
    make_spec,
)


def _child_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=500)
    ap.add_argument("--end", type=float, default=1000.0)
    ap.add_argument("--period", type=float, default=0.2)
    ap.add_argument("--cpu", type=int, default=0)
    ap.add_argument("--folder", default="/tmp/wmds-city")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    t = time.perf_counter()
    scn = generate_scenario(args.folder, network="random", size=args.size, seed=11,
                            end_s=args.end, period_s=args.period, tls="guess", teleport=True)
    gen_s = time.perf_counter() - t
    root = ET.parse(scn.net).getroot()
    junctions = [j for j in root.iter("junction") if j.get("type") != "internal"]
    n_tls = sum(j.get("type") == "traffic_light" for j in junctions)
    n_veh = sum(1 for _ in ET.parse(scn.routes).getroot().iter("vehicle"))
    print(f"generated in {gen_s:.1f} s: {len(junctions)} junctions ({n_tls} signalised), "
          f"{n_veh} vehicles", flush=True)

    t = time.perf_counter()
    c = _child_cpu_s()
    rows = mining.mine(scn.config, seed=0)
    mining_s = time.perf_counter() - t
    mining_cpu_s = _child_cpu_s() - c
    kinds = Counter(m.kind for m in rows)
    sig_left = sum(m.kind == "left-turn" and m.signalised for m in rows)
    print(f"mining: {mining_s:.1f} s (SUMO processes' CPU {mining_cpu_s:.1f} s), "
          f"{len(rows)} maneuvers {dict(kinds)}, "
          f"{sig_left} signalised left turns", flush=True)

    pick = next(m for m in rows if m.kind == "left-turn" and m.signalised
                and m.depart_s >= args.end / 2 and m.begin_s - m.depart_s > 6.0
                and (math.isnan(m.arrival_s) or m.arrival_s - m.end_s > 4.0))
    run = ConfigRun(str(scn.config), pick.vehicle, pick.begin_s - mining.LEAD_IN_S,
                    pick.end_s + mining.LEAD_OUT_S)
    t = time.perf_counter()
    c = _child_cpu_s()
    ref = SUMOCFG_SOURCE.reference(make_spec(run)[len(SUMOCFG_PREFIX):], 0.001, seed=0)
    reference_s = time.perf_counter() - t
    reference_cpu_s = _child_cpu_s() - c  # the SUMO children (load check, run)
    q = reference_quality(ref)
    print(f"reference of '{pick.vehicle}' ({run.begin_s:.1f}..{run.end_s:.1f} s): "
          f"{reference_s:.1f} s (SUMO CPU {reference_cpu_s:.1f} s); quality {q}", flush=True)
    out = {
        "junctions": len(junctions), "signalised_junctions": n_tls, "vehicles": n_veh,
        "generate_s": gen_s, "mining_s": mining_s, "mining_cpu_s": mining_cpu_s,
        "maneuvers": dict(kinds),
        "signalised_left_turns": sig_left, "ego": pick.vehicle,
        "window_s": [run.begin_s, run.end_s], "reference_s": reference_s,
        "reference_cpu_s": reference_cpu_s,
        "reference_quality": q, "cpu": args.cpu, "targets": {"mining_s": 60.0,
                                                             "reference_s": 30.0},
    }
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0 if mining_s <= 60.0 and reference_s <= 30.0 else 1


if __name__ == "__main__":
    sys.exit(main())
