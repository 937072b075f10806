"""One-step spikes of the allocated wheel forces (issue #11/#15 measurement, session 5).

    PYTHONPATH=. .venv/bin/python benchmarks/alloc_spikes.py [--scenarios a,b] [--setup dynCLC]
                                                             [--set key=value ...]

Per run (default: every SUMO and highway-env scenario, dynCLC, hall radius 10 m as
``wmds compare-cueing``): the steps on which some wheel's demanded force ``D.F_DEM`` (after
the allocation, before the tire) moves by more than :data:`STEP_N` from the step before, and
of those the one-step spikes: the step after returns to within :data:`RETURN_FRACTION` of that
move of the step before. A spike is an allocation that is off for one step only (the demand
``D.AX_CMD`` ... is smooth there): in the default code it comes from
``allocation.distribute_forces`` when its warm Newton (from the previous step's multipliers)
fails and the reweighting restarts from the weights of the last step that needed it, which can
be seconds old (README "Jolts at a crawl", session 5; fixed since: ``alloc_fix.md``).

Per run also the driver's jerk (``urban_jerk.planar_jerk`` of ``SimulationResult.perceived``):
its maximum after :data:`START_S` (the run's overall maximum is the start transient of the
first steps) and the largest jerk within :data:`WINDOW_S` after each spike.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from urban_jerk import parsed_set, planar_jerk  # noqa: E402

from wmds_service.control.layout import D  # noqa: E402
from wmds_service.control.params import SETUPS  # noqa: E402
from wmds_service.runner import prepare_job, run_job  # noqa: E402
from wmds_service.studies.compare_cueing import default_scenarios  # noqa: E402

STEP_N = 50.0  # a wheel-force change [N per control step] counted as a step
RETURN_FRACTION = 0.3  # a spike: the next step is back within this fraction of the move
START_S = 0.5  # s, the start transient left out of the jerk maximum
WINDOW_S = 0.1  # s, after a spike: the jerk it gives the driver


def spikes(forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the steps > STEP_N and of the one-step spikes in ``forces`` (steps, 3)."""
    move = np.abs(forces[1:-1] - forces[:-2]).max(axis=1)
    back = np.abs(forces[2:] - forces[:-2]).max(axis=1)
    steps = np.nonzero(move > STEP_N)[0] + 1
    spike = np.nonzero((move > STEP_N) & (back < RETURN_FRACTION * move))[0] + 1
    return steps, spike


def traffic_arguments(description: str,
                      argv: list[str] | None) -> tuple[str, dict[str, Any], list[str]]:
    """``--setup``, ``--scenarios``, ``--set`` of the allocation benchmarks: the setup, the
    parameters (hall radius 10 m unless set) and the scenarios (default: every traffic
    scenario); a bad setup or ``--set`` item is an argparse error naming it."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--setup", default="dynCLC")
    ap.add_argument("--scenarios", default="", help="comma-separated (default: all traffic)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    if a.setup not in SETUPS:
        ap.error(f"--setup {a.setup!r}: choose one of {', '.join(SETUPS)}")
    params: dict[str, Any] = {"workspace.limit_m": 10.0, **parsed_set(ap, a.set)}
    return a.setup, params, a.scenarios.split(",") if a.scenarios else default_scenarios()


def main(argv: list[str] | None = None) -> int:
    setup, params, names = traffic_arguments(__doc__.splitlines()[0], argv)
    for name in names:
        result, _ = run_job(prepare_job(name, setup, None, params))
        d = np.asarray(result.diagnostics, dtype=float)
        dt = result.plant_params.solver.dt_s
        steps, spike = spikes(d[:, D.F_DEM:D.F_DEM + 3])
        worst = max((float(np.abs(d[k, D.F_DEM:D.F_DEM + 3] - d[k - 1, D.F_DEM:D.F_DEM + 3]).max())
                     for k in spike), default=0.0)
        ax, ay, _ = result.perceived()
        jerk = planar_jerk(ax, ay, dt)
        start = int(round(START_S / dt))
        after = [float(jerk[max(k - 5, 0):k + int(round(WINDOW_S / dt))].max()) for k in spike]
        print(f"{name:19s} wheel-force steps > {STEP_N:g} N: {len(steps):3d}, one-step spikes "
              f"{len(spike):2d} (largest {worst:4.0f} N) at "
              + ", ".join(f"{k * dt:.3f}" for k in spike[:8]) + " s; driver's jerk max after "
              f"{START_S:g} s {jerk[start:].max():.2f} m/s^3, after the spikes "
              + (", ".join(f"{j:.2f}" for j in after[:8]) or "-"), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
