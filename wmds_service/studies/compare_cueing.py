"""``wmds compare-cueing``: the classical MCA against the model-predictive one, per scenario.

Every SUMO and highway-env scenario (or a chosen subset) runs three times with the same setup
and hall (``workspace.limit_m``, default the issue's 10 m radius): the classical MCA, the MPC
with the reference's future known (``mca.preview = true``) and the MPC with the live-traffic
prediction (``false``). Writes ``compare.md`` (the table and the targets of issue #15),
``compare.json`` (every run's metrics) and per scenario ``<scenario>_perceived.png`` (the
perceived specific force and tilt rates, vehicle vs. each MCA) and ``<scenario>_floor.png``
(the hall-floor path of each with the boundary).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.perception import CHANNELS

VARIANTS: dict[str, dict[str, Any]] = {
    "classical": {"mca.mode": "classical"},
    "mpc": {"mca.mode": "mpc", "mca.preview": 1},
    "mpc_nopreview": {"mca.mode": "mpc", "mca.preview": 0},
}
SCORE_REDUCTION_TARGET = 0.30  # issue #15: with preview, perception.score >= 30 % lower


def default_scenarios() -> list[str]:
    """Every SUMO and highway-env scenario of the library."""
    from wmds_service.runner import list_scenarios

    return [s.name for s in list_scenarios() if s.source in ("sumo", "highway-env")]


def _row(metrics: dict[str, Any], wall_s: float) -> dict[str, Any]:
    p = metrics["perception"]
    w = metrics["workspace"]
    row: dict[str, Any] = {
        "score": p["score"],
        "channels": {ch: p[ch]["rms_error"] / p[ch]["threshold"] for ch in CHANNELS},
        "false_cue_s": float(sum(p[ch]["false_cue_s"] for ch in CHANNELS)),
        "max_distance_m": w["max_distance_m"],
        "exceeds_limit": w.get("exceeds_limit"),
        "max_tilt_rad": w["max_tilt_rad"],
        "finite": metrics["finite"],
        "wall_s": wall_s,
        "realtime_factor": metrics["duration_s"] / wall_s if wall_s > 0 else math.inf,
    }
    if "mca" in metrics:
        m = metrics["mca"]
        row.update({"solver": m.get("solver", "osqp"), "solves": m["solves"],
                    "fallback_shifted": m["fallback_shifted"],
                    "fallback_classical": m["fallback_classical"],
                    "solve_ms_p99": m["solve_time_ms"]["p99"],
                    "solve_cpu_ms_p50": m["solve_cpu_ms"]["p50"],
                    "solve_cpu_ms_p99": m["solve_cpu_ms"]["p99"],
                    "solve_cpu_ms_max": m["solve_cpu_ms"]["max"],
                    "iterations_mean": m["iterations_mean"]})
    return row


def _plots(name: str, results: dict[str, Any], limit_m: float, out_dir: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wmds_service.perception import perceived_signals

    colors = {"classical": "tab:blue", "mpc": "tab:red", "mpc_nopreview": "tab:orange"}
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for i, ch in enumerate(("fx", "fy", "roll_rate", "pitch_rate")):
        ax = axes[i]
        first = True
        for variant, res in results.items():
            sig = perceived_signals(res)
            t = res.t_s
            if first:
                ax.plot(t, sig[ch][0], "k", lw=1.4, label="vehicle (perceived)")
                first = False
            ax.plot(t, sig[ch][1], color=colors[variant], lw=0.9, label=variant)
        ax.set_ylabel(f"perceived {ch}")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{name}: perceived signals (otolith / canal models)")
    fig.tight_layout()
    p1 = out_dir / f"{name}_perceived.png"
    fig.savefig(p1, dpi=90)
    plt.close(fig)

    from plant.layout import X

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    a = np.linspace(0, 2 * math.pi, 361)
    ax.plot(limit_m * np.cos(a), limit_m * np.sin(a), "k--", lw=1, label=f"hall r = {limit_m} m")
    for variant, res in results.items():
        px = res.states[:, X.POS_X].astype(np.float64)
        py = res.states[:, X.POS_Y].astype(np.float64)
        ax.plot(px - px[0], py - py[0], color=colors[variant], lw=1, label=variant)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{name}: hall floor")
    fig.tight_layout()
    p2 = out_dir / f"{name}_floor.png"
    fig.savefig(p2, dpi=90)
    plt.close(fig)
    return [p1.name, p2.name]


def _targets(rows: dict[str, dict[str, Any]]) -> dict[str, bool]:
    c, m, n = rows["classical"], rows["mpc"], rows["mpc_nopreview"]
    return {
        "preview_score_30pct": m["score"] <= (1.0 - SCORE_REDUCTION_TARGET) * c["score"],
        # the MPC runs (the classical MCA has no hall: its exceeding is in the table)
        "inside_hall": not (m["exceeds_limit"] or n["exceeds_limit"]),
        "false_cues_not_higher": m["false_cue_s"] <= c["false_cue_s"],
        "nopreview_not_worse": n["score"] <= c["score"],
    }


def table(report: dict[str, Any]) -> str:
    lines = ["| scenario | classical score | MPC score (Δ) | MPC no-preview score (Δ) | "
             "false cue s cl / MPC / no-prev | max dist m cl / MPC / no-prev | "
             "exceeds cl / MPC / no-prev | fallbacks shifted/classical (MPC; no-prev) | "
             "solve CPU ms p50 / p99 / max (MPC; no-prev p99) | real-time factor MPC | "
             "targets (30 %, hall, cues, no-prev) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, sc in report["scenarios"].items():
        if "error" in sc:
            lines.append(f"| {name} | failed: {sc['error']} | | | | | | | | | |")
            continue
        r = sc["runs"]
        c, m, n = r["classical"], r["mpc"], r["mpc_nopreview"]
        t = sc["targets"]

        def rel(x: dict[str, Any], base: float = c["score"]) -> str:
            return f"{x['score']:.2f} ({100 * (x['score'] / base - 1):+.0f} %)"

        marks = " ".join("✓" if t[k] else "✗" for k in (
            "preview_score_30pct", "inside_hall", "false_cues_not_higher",
            "nopreview_not_worse"))
        lines.append(
            f"| {name} | {c['score']:.2f} | {rel(m)} | {rel(n)} | "
            f"{c['false_cue_s']:.1f} / {m['false_cue_s']:.1f} / {n['false_cue_s']:.1f} | "
            f"{c['max_distance_m']:.1f} / {m['max_distance_m']:.1f} / "
            f"{n['max_distance_m']:.1f} | "
            + " / ".join("yes" if x["exceeds_limit"] else "no" for x in (c, m, n)) + " | "
            f"{m['fallback_shifted']}/{m['fallback_classical']}; "
            f"{n['fallback_shifted']}/{n['fallback_classical']} | "
            f"{m['solve_cpu_ms_p50']:.2f} / {m['solve_cpu_ms_p99']:.2f} / "
            f"{m['solve_cpu_ms_max']:.2f}; {n['solve_cpu_ms_p99']:.2f} | "
            f"{m['realtime_factor']:.0f} | {marks} |")
    return "\n".join(lines)


def compare_cueing(out_dir: Path, scenarios: list[str] | None = None, *, setup: str = "dynCLC",
                   limit_m: float = 10.0, duration_s: float | None = None,
                   plots: bool = True) -> dict[str, Any]:
    """Run every scenario with each MCA variant (:data:`VARIANTS`) and write the report.
    Returns ``{"scenarios": {name: {"runs": {variant: row}, "targets": {...}}}, "table": str}``
    (a run that raises is recorded as the scenario's ``error``)."""
    from wmds_service.runner import prepare_job, run_job

    out_dir.mkdir(parents=True, exist_ok=True)
    names = scenarios or default_scenarios()
    report: dict[str, Any] = {"setup": setup, "limit_m": limit_m, "scenarios": {}}
    metrics_all: dict[str, Any] = {}
    for name in names:
        rows: dict[str, dict[str, Any]] = {}
        results: dict[str, Any] = {}
        try:
            for variant, params in VARIANTS.items():
                job = prepare_job(name, setup, duration_s,
                                  {**params, "workspace.limit_m": limit_m})
                t0 = time.perf_counter()
                res, metrics = run_job(job)
                wall = time.perf_counter() - t0
                rows[variant] = _row(metrics, wall)
                results[variant] = res
                metrics_all[f"{name}/{variant}"] = metrics
        except (ValueError, RuntimeError, ArithmeticError) as exc:
            report["scenarios"][name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        entry: dict[str, Any] = {"runs": rows, "targets": _targets(rows)}
        if plots:
            entry["plots"] = _plots(name, results, limit_m, out_dir)
        report["scenarios"][name] = entry
    tab = table(report)
    report["table"] = tab
    md = [f"# Classical vs. model-predictive cueing ({setup}, hall radius {limit_m} m)", "",
          "perception.score: sum over fx, fy, roll, pitch, yaw rate of RMS perceived error / "
          "detection threshold (lower is better). Δ relative to the classical MCA on the same "
          "run. Targets (issue #15): MPC with preview ≥ 30 % lower score, no run outside the "
          "hall, MPC false cues not higher, MPC without preview not worse.", "", tab, ""]
    for name, sc in report["scenarios"].items():
        for png in sc.get("plots", []):
            md.append(f"![{name}]({png})")
    (out_dir / "compare.md").write_text("\n".join(md) + "\n")
    (out_dir / "compare.json").write_text(json.dumps(
        {**report, "metrics": metrics_all}, indent=1, default=str))
    return report
