"""``wmds tune``: the repeatable method behind the PI gains in the control parameter file.

The paper's integral gains are lost from its Table 4 (it says only that they were "iteratively
chosen", with Kp = 0). Here: a grid over Ki_a (ax and ay share one gain) x Ki_yaw, each point
run with kinCLC and dynCLC on ``tjunction`` and ``horizontal8`` (tilt and washout off, as in the
paper), objective = the sum over those four runs of RMS(Δax) + RMS(Δay) + 1 m·RMS(Δψ̈). The
grid point with the lowest objective is the default (``pi.ki_ax_1_s``, ``pi.ki_ay_1_s``,
``pi.ki_yaw_1_s`` in ``wmds_service/data/control_default.toml``).
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wmds_service.studies.reproduce import score
from wmds_service.studies.sweep import SweepJob, run_sweep

TUNE_SCENARIOS = ("tjunction", "horizontal8")
TUNE_SETUPS = ("kinCLC", "dynCLC")
DEFAULT_KI_A = (4.0, 8.0, 16.0, 32.0)
DEFAULT_KI_YAW = (4.0, 8.0, 16.0)


def tune(out_dir: Path, *, ki_a: Sequence[float] = DEFAULT_KI_A,
         ki_yaw: Sequence[float] = DEFAULT_KI_YAW, workers: int | None = None,
         progress: bool = True) -> dict[str, Any]:
    """Run the grid; write ``tune.json``; return the ranking and the best gains."""
    from wmds_service.outputs import atomic_write

    points = list(itertools.product(ki_a, ki_yaw))
    jobs = [SweepJob(scenario=sc, setup=st, params={
        "pi.ki_ax_1_s": ka, "pi.ki_ay_1_s": ka, "pi.ki_yaw_1_s": kz})
        for ka, kz in points for sc in TUNE_SCENARIOS for st in TUNE_SETUPS]
    rows = run_sweep(jobs, workers=workers, progress=progress)
    per_point: dict[tuple[float, float], float] = {}
    for job, row in zip(jobs, rows, strict=True):
        key = (job.params["pi.ki_ax_1_s"], job.params["pi.ki_yaw_1_s"])
        value = score(row["metrics"]) if "metrics" in row else float("inf")
        per_point[key] = per_point.get(key, 0.0) + value
    ranking = sorted(({"ki_a_1_s": k[0], "ki_yaw_1_s": k[1], "objective_m_s2": v}
                      for k, v in per_point.items()), key=lambda r: r["objective_m_s2"])
    result = {"method": __doc__.split("\n\n")[1].replace("\n", " "), "ranking": ranking,
              "best": ranking[0]}
    out_dir.mkdir(parents=True, exist_ok=True)
    with atomic_write(out_dir / "tune.json") as fh:
        json.dump(result, fh, indent=2)
    return result
