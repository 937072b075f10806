"""``wmds scenarios-report``: every scenario x dynCLC (and kinOLC for contrast).

For each scenario: acceleration errors and the workspace it needs (how big a hall), with the
scenario's default cueing (paper maneuvers: tilt coordination and washout off; traffic: on).
Writes ``scenarios.md``, ``scenarios.json`` and per run a folder with metrics.json and plots
(``workspace.png`` is the WMDS path over the hall floor).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from wmds_service.perception import report_cells
from wmds_service.studies.sweep import SweepJob, run_sweep

REPORT_SETUPS = ("dynCLC", "kinOLC")


def report_jobs(out_dir: Path, scenarios: list[str] | None = None) -> list[SweepJob]:
    from wmds_service.runner import list_scenarios

    names = scenarios or [s.name for s in list_scenarios() if s.name != "standstill"]
    return [SweepJob(scenario=sc, setup=st, out_dir=str(out_dir / "runs" / f"{sc}__{st}"),
                     plots=True) for sc in names for st in REPORT_SETUPS]


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| scenario | source | setup | cueing | RMS Δax | RMS Δay | RMS Δψ̈ | p95 \\|Δay\\| | "
             "perception score | false cue s fx/fy/φ̇/θ̇/ψ̇ | "
             "max dist m | bbox m | hull m² | tilt rad | friction use | energy kJ |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['scenario']} | | {r['setup']} | | failed: {r['error']} "
                         "| | | | | | | | | | | |")
            continue
        m = r["metrics"]
        e = m["errors"]
        w = m["workspace"]
        a = m["actuators"]
        cue = r.get("cueing", "")
        lines.append(
            f"| {r['scenario']} | {m['source']} | {r['setup']} | {cue} | {e['ax']['rms']:.3f} | "
            f"{e['ay']['rms']:.3f} | {e['yaw_acc']['rms']:.3f} | {e['ay']['p95_abs']:.3f} | "
            f"{report_cells(m)} | {w['max_distance_m']:.1f} | "
            f"{w['bbox_m'][0]:.1f} x {w['bbox_m'][1]:.1f} | "
            f"{w['hull_area_m2']:.0f} | {w['max_tilt_rad']:.3f} | "
            f"{a['friction_utilization_max']:.2f} | {a['energy_j'] / 1000:.0f} |")
    return "\n".join(lines)


def scenarios_report(out_dir: Path, *, scenarios: list[str] | None = None,
                     workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    from wmds_service.outputs import atomic_write
    from wmds_service.runner import get_scenario

    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = report_jobs(out_dir, scenarios)
    rows = run_sweep(jobs, workers=workers, progress=progress)
    for r in rows:
        r["cueing"] = "on" if get_scenario(r["scenario"]).cueing_on_by_default else "off"
    doc = [{k: v for k, v in r.items() if k != "params"} for r in rows]
    with atomic_write(out_dir / "scenarios.json") as fh:
        json.dump(doc, fh, indent=2)
    tab = table(rows)
    md = ["# Scenario library: acceleration error and workspace", "",
          "Each scenario with its default cueing (paper maneuvers: tilt coordination and "
          "washout off, the WMDS drives them at full scale; traffic: on). Errors are "
          "reference − simulated (eq. 9-11) and include what cueing leaves out by design. "
          "Perception score: Σ over fx, fy, roll, pitch, yaw rate of the RMS error between the "
          "perceived vehicle and perceived simulator (otolith and canal models), each in "
          "multiples of its detection threshold; false cue: seconds in which the simulator's "
          "perceived signal is above threshold and the vehicle's is not (or of opposite "
          "sign), per channel (README, metrics.json).", "",
          tab, "", "## Workspace (WMDS path over the hall floor)", ""]
    for job in jobs:
        if job.setup == "dynCLC":
            rel = Path(job.out_dir or "").relative_to(out_dir) / "workspace.png"
            md.append(f"![{job.scenario}]({rel.as_posix()})")
    with atomic_write(out_dir / "scenarios.md") as fh:
        fh.write("\n".join(md) + "\n")
    return {"rows": rows, "table": tab}
