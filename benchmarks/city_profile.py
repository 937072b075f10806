"""Where the mining's time goes: cProfile of one mining run, in this process (bench_city.md).

    PYTHONPATH=. nice -n 19 .venv/bin/python benchmarks/city_profile.py /tmp/wmds-city/run.sumocfg

Runs :func:`wmds_service.scenarios.maneuvers.mine_in_child` here (libsumo in this process;
pinned to CPU 0) under cProfile and prints wall and CPU time and the 12 most expensive
functions by own time (cProfile's times are wall times).
"""

from __future__ import annotations

import cProfile
import os
import pstats
import sys
import time


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    from wmds_service.scenarios.maneuvers import mine_in_child

    os.sched_setaffinity(0, {0})
    t0, c0 = time.perf_counter(), time.process_time()
    prof = cProfile.Profile()
    prof.enable()
    out = mine_in_child(args[0], 0)
    prof.disable()
    print(f"wall {time.perf_counter() - t0:.1f} s, CPU {time.process_time() - c0:.1f} s, "
          f"{len(out['kind'])} maneuvers")
    pstats.Stats(prof).sort_stats("tottime").print_stats(12)
    return 0


if __name__ == "__main__":
    sys.exit(main())
