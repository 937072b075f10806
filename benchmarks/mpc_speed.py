"""Cost of the model-predictive MCA per configuration, side by side in one process (issue #15).

    PYTHONPATH=. .venv/bin/python benchmarks/mpc_speed.py [--scenarios a,b] [--limit 10]
                                                          [--json out.json]

Each scenario runs once per configuration of :data:`CONFIGS` (``mca.mode = mpc``, preview on,
hall radius ``--limit``): ``before`` is the grid and solver of the first MPC (OSQP, a solve
every 50 ms on 15 stages of 0.2 s), the others change one thing at a time up to the defaults.
Per run: the QP solve's thread CPU time per MPC step (``metrics.json["mca"]["solve_cpu_ms"]``:
p50, p99, max), the mean iterations, the fallbacks, the CPU time of ``simulate`` (process
time: the loop, the Python around the solves and the solves) and its real-time factor
(simulated seconds / CPU seconds), and ``perception.score``. The numba kernels are compiled
by a short warm-up run first, so no configuration pays for them.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

CONFIGS: dict[str, dict[str, Any]] = {
    "before (osqp, 20 Hz, 15 x 0.2 s)": {"mca.solver": "osqp", "mca.solve_period_s": 0.05,
                                         "mca.step_s": 0.2, "mca.stage_growth": 1.0},
    "osqp, 10 Hz, 0.1 s x 1.5^k": {"mca.solver": "osqp"},
    "piqp, 20 Hz, 15 x 0.2 s": {"mca.solver": "piqp", "mca.solve_period_s": 0.05,
                                "mca.step_s": 0.2, "mca.stage_growth": 1.0},
    "defaults (piqp, 10 Hz, 0.1 s x 1.5^k)": {},
}


def run(scenarios: list[str], limit_m: float) -> list[dict[str, Any]]:
    from wmds_service.control.params import get_setup
    from wmds_service.metrics import compute_metrics
    from wmds_service.runner import job_reference, prepare_job, run_job
    from wmds_service.simulation import simulate

    base = {"mca.mode": "mpc", "mca.preview": 1, "workspace.limit_m": limit_m}
    run_job(prepare_job(scenarios[0], "dynCLC", 1.0, base))  # compile the kernels
    rows = []
    for name in scenarios:
        for label, over in CONFIGS.items():
            job = prepare_job(name, "dynCLC", None, {**base, **over})
            ref = job_reference(job, 0)
            setup = get_setup(job.setup_name)
            c0 = time.process_time()
            res = simulate(ref, setup, job.plant, job.control)
            cpu = time.process_time() - c0
            metrics = compute_metrics(res, overrides=job.overrides,
                                      limit_m=job.workspace_limit_m)
            m = metrics["mca"]
            rows.append({
                "scenario": name, "config": label, "solver": m["solver"],
                "solves": m["solves"], "solve_cpu_ms": m["solve_cpu_ms"],
                "iterations_mean": m["iterations_mean"],
                "fallbacks": m["fallback_shifted"] + m["fallback_classical"],
                "simulate_cpu_s": cpu, "duration_s": metrics["duration_s"],
                "realtime_factor_cpu": metrics["duration_s"] / cpu,
                "score": metrics["perception"]["score"],
            })
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| scenario | configuration | solves | solve CPU ms p50 / p99 / max | iterations | "
             "fallbacks | simulate CPU s | real-time factor (CPU) | perception.score |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["solve_cpu_ms"]
        lines.append(f"| {r['scenario']} | {r['config']} | {r['solves']} | {s['p50']:.2f} / "
                     f"{s['p99']:.2f} / {s['max']:.2f} | {r['iterations_mean']:.1f} | "
                     f"{r['fallbacks']} | {r['simulate_cpu_s']:.2f} | "
                     f"{r['realtime_factor_cpu']:.0f} | {r['score']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenarios", default="sumo-right-turn,hwenv-intersection")
    p.add_argument("--limit", type=float, default=10.0, help="hall radius [m]")
    p.add_argument("--json", default=None, help="write the rows here")
    a = p.parse_args()
    rows = run([s.strip() for s in a.scenarios.split(",") if s.strip()], a.limit)
    print(table(rows))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
