"""Reference quality of generated-grid turn egos at a config's step length (bench_city.md).

    PYTHONPATH=. nice -n 19 .venv/bin/python benchmarks/city_step_quality.py 1 0.5 \
        [--folder /tmp/wmds-step-quality] [--per-kind 6]

For each step length: the test grid of ``tests/wmds_service/scenarios/test_sumocfg.py``
(netgenerate 4x4, lights everywhere, randomTrips seed 7) with ``step-length`` written into
its config, mined, and the first ``--per-kind`` left turns, right turns and U-turns whose
vehicle departs 6 s before and drives on 4 s after them run as ``wmds run --maneuver``
would (5 s lead-in, 3 s run-out); prints jerk p99, yaw acceleration max and the heading
change of each reference.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from wmds_service.scenarios import maneuvers as mining
from wmds_service.scenarios.path_reference import reference_quality
from wmds_service.scenarios.sumo_generate import generate_scenario
from wmds_service.scenarios.sumocfg_source import SUMOCFG_PREFIX, SUMOCFG_SOURCE, make_spec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("steps", type=float, nargs="+", help="step lengths (s)")
    ap.add_argument("--folder", default="/tmp/wmds-step-quality")
    ap.add_argument("--per-kind", type=int, default=6)
    args = ap.parse_args(argv)
    for step in args.steps:
        scn = generate_scenario(Path(args.folder) / f"step{step:g}", network="grid", size=4,
                                seed=7, end_s=150.0, period_s=2.0, tls="all")
        scn.config.write_text(scn.config.read_text().replace(
            '<time><begin value="0"/></time>',
            f'<time><begin value="0"/><step-length value="{step:g}"/></time>'))
        rows = mining.mine(scn.config, seed=0)
        for kind in ("left-turn", "right-turn", "u-turn"):
            picks = [m for m in rows if m.kind == kind and m.begin_s - m.depart_s > 6.0
                     and (math.isnan(m.arrival_s) or m.arrival_s - m.end_s > 4.0)]
            for m in picks[:args.per_kind]:
                run = mining.maneuver_run(scn.config, m.index, seed=0)
                ref = SUMOCFG_SOURCE.reference(make_spec(run)[len(SUMOCFG_PREFIX):], 0.001)
                q = reference_quality(ref)
                print(f"step {step:g} s {kind:10s} vehicle {m.vehicle:>4s}: jerk p99 "
                      f"{q['jerk_p99_abs']:5.2f} m/s^3, yaw acc max "
                      f"{q['yaw_acc_max_abs']:4.2f} rad/s^2, heading change "
                      f"{float(ref.yaw_rad[-1] - ref.yaw_rad[0]):+.2f} rad", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
