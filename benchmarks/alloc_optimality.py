"""How far the closed loop's wheel-force distribution is from the min-max one (session 5).

    PYTHONPATH=. .venv/bin/python benchmarks/alloc_optimality.py [--scenarios a,b]
                                                                 [--setup dynCLC] [--set k=v ...]

Per run (default: every SUMO and highway-env scenario, hall radius 10 m as
``wmds compare-cueing``): the largest friction utilisation max_i |F_i|/Fz_i of the allocated
forces ``D.F_DEM`` (the closed loop's warm-started ``distribute_forces``) against that of a cold
call on the same step's demand ``D.AX_CMD``, ``AY_CMD``, ``YAW_ACC_CMD`` run to convergence
(the min-max distribution, checked against SLSQP in ``tests/.../test_allocation.py``): the
largest excess and on how many steps it exceeds :data:`EXCESS` (steps with a cap or no demand
left out).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from alloc_spikes import traffic_arguments  # noqa: E402

from wmds_service.control.allocation import (  # noqa: E402
    DISTRIBUTE_WORK,
    distribute_forces,
    wheel_loads,
)
from wmds_service.control.layout import C, D  # noqa: E402
from wmds_service.control.params import SETUPS, build_control_vector  # noqa: E402
from wmds_service.runner import prepare_job, run_job  # noqa: E402

EXCESS = 0.01  # relative excess of the max utilisation counted
COLD_ITERATIONS = 30  # reweighting iterations of the cold reference (then its fallback)
NO_CAP = 10.0  # friction-limit argument that never scales the reference down


def excess(name: str, setup: str, params: dict[str, Any]) -> tuple[float, int, int, float]:
    """Largest relative excess, steps above EXCESS, steps compared, time of the largest [s]."""
    job = prepare_job(name, setup, None, params)
    result, _ = run_job(job)
    d = np.asarray(result.diagnostics, dtype=float)
    c = build_control_vector(job.control, job.plant, SETUPS[setup], full_scale=False)
    m = c[C.MASS]
    wx = c[C.WHEEL_X:C.WHEEL_X + 3].copy()
    wy = c[C.WHEEL_Y:C.WHEEL_Y + 3].copy()
    fz = np.empty(3)
    f = np.empty(6)
    work = np.empty(DISTRIBUTE_WORK)
    ex = np.zeros(len(d))
    compared = 0
    for k in range(len(d)):
        ax, ay, yaw = d[k, D.AX_CMD], d[k, D.AY_CMD], d[k, D.YAW_ACC_CMD]
        wheel_loads(ax, ay, m, c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], fz)
        u_ref = distribute_forces(m * ax, m * ay, c[C.IZZ] * yaw, fz, wx, wy, COLD_ITERATIONS,
                                  NO_CAP, f, np.zeros(3), work)
        if u_ref < 1e-6 or u_ref > c[C.MU_LIM]:
            continue
        compared += 1
        ex[k] = float((d[k, D.F_DEM:D.F_DEM + 3] / fz).max()) / u_ref - 1.0
    k_max = int(np.argmax(ex))
    t_max = k_max * result.plant_params.solver.dt_s
    return float(ex[k_max]), int(np.sum(ex > EXCESS)), compared, t_max


def main(argv: list[str] | None = None) -> int:
    setup, params, names = traffic_arguments(__doc__.splitlines()[0], argv)
    for name in names:
        worst, above, compared, t = excess(name, setup, params)
        print(f"{name:19s} max utilisation above the min-max: largest {100 * worst:5.1f} % "
              f"(at {t:.3f} s), > {100 * EXCESS:g} % on {above} of {compared} steps", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
