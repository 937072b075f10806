"""``wmds reproduce``: the paper's comparison (§4, Fig. 11-14, tire analysis §4.3), measured.

Runs tjunction, horizontal8 and horizontal8-slow x the four setups, and the cornering-stiffness
sweep 16, 40, 67, 93.8 kN/rad (plant tire LKY and the MC's c_alpha together) x the four setups
on horizontal8. Tilt coordination and washout are off (paper §4), so the reference is the
vehicle's own ax, ay, yaw acceleration and the WMDS drives the maneuver at full scale.

Each finding of SPEC §6 is evaluated by a stated rule on measured numbers; a finding that does
not hold is reported as not reproduced, with the numbers.

Error score of a run: RMS(Δax) + RMS(Δay) + (1 m)·RMS(Δψ̈) in m/s² (the yaw term taken at a
lever of 1 m), Δ = reference − simulated (eq. 9-11). A setup "works" on a run when the lateral
error RMS is below a quarter of the reference's lateral RMS (three quarters rendered).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.perception import report_cells
from wmds_service.studies.sweep import SweepJob, run_sweep

PAPER_MANEUVERS = ("tjunction", "horizontal8", "horizontal8-slow")
SETUP_ORDER = ("kinOLC", "dynOLC", "kinCLC", "dynCLC")
NOMINAL_C_ALPHA = 67000.0  # N/rad, paper Table 1
SWEEP_C_ALPHA = (16000.0, 40000.0, 67000.0, 93800.0)  # paper §4.3
WORKS_FRACTION = 0.25
DRIFT_RATIO = 10.0
DRIFT_MAX_OK_M = 5.0
LITTLE_CHANGE = 0.5  # 93.8 kN/rad: score within +-50 % of 67 kN/rad


def score(m: dict[str, Any]) -> float:
    e = m["errors"]
    return e["ax"]["rms"] + e["ay"]["rms"] + 1.0 * e["yaw_acc"]["rms"]


def reproduce_jobs() -> list[SweepJob]:
    jobs = [SweepJob(scenario=sc, setup=st, keep_signals=10)
            for sc in PAPER_MANEUVERS for st in SETUP_ORDER]
    for ca in SWEEP_C_ALPHA:
        if ca == NOMINAL_C_ALPHA:
            continue  # the nominal horizontal8 runs above are the 67 kN/rad point
        jobs += [SweepJob(scenario="horizontal8", setup=st,
                          params={"tire.cornering_stiffness_scale": ca / NOMINAL_C_ALPHA})
                 for st in SETUP_ORDER]
    return jobs


def _ay_ref_rms(signals: dict[str, list[float]]) -> float:
    a = np.asarray(signals["ay_ref"])
    return float(np.sqrt(np.mean(a * a)))


def evaluate(runs: list[dict[str, Any]], ay_ref_rms: dict[str, float]) -> list[dict[str, Any]]:
    """The findings of SPEC §6, each with ``reproduced`` and the numbers behind it."""
    def get(sc: str, st: str, ca: float = NOMINAL_C_ALPHA) -> dict[str, Any]:
        for r in runs:
            if r["scenario"] == sc and r["setup"] == st and math.isclose(
                    r["cornering_stiffness_n_per_rad"], ca):
                return r["metrics"]
        raise KeyError((sc, st, ca))

    def works(m: dict[str, Any], sc: str) -> bool:
        return m["errors"]["ay"]["rms"] < WORKS_FRACTION * ay_ref_rms[sc]

    findings = []
    # 1. closed loop beats open loop on both maneuvers
    nums = {f"{sc}/{st}": round(score(get(sc, st)), 4)
            for sc in ("tjunction", "horizontal8") for st in SETUP_ORDER}
    ok = all(score(get(sc, f"{mc}CLC")) < score(get(sc, f"{mc}OLC"))
             for sc in ("tjunction", "horizontal8") for mc in ("kin", "dyn"))
    findings.append({"id": "closed_loop_beats_open_loop", "reproduced": ok,
                     "rule": "score(xCLC) < score(xOLC) for kin and dyn on tjunction and "
                     "horizontal8", "scores_m_s2": nums})
    # 2. dynamic beats kinematic on the horizontal-8
    ok = all(score(get("horizontal8", f"dyn{lp}")) < score(get("horizontal8", f"kin{lp}"))
             for lp in ("OLC", "CLC"))
    findings.append({"id": "dynamic_beats_kinematic_on_horizontal8", "reproduced": ok,
                     "rule": "score(dynX) < score(kinX) on horizontal8 for OLC and CLC",
                     "scores_m_s2": {st: round(score(get("horizontal8", st)), 4)
                                     for st in SETUP_ORDER}})
    # 3. kinOLC drifts on the horizontal-8, dynCLC does not
    dk = get("horizontal8", "kinOLC")["tracking"]["path_deviation_max_m"]
    dd = get("horizontal8", "dynCLC")["tracking"]["path_deviation_max_m"]
    findings.append({"id": "kinOLC_drifts_dynCLC_does_not", "reproduced":
                     bool(dk > DRIFT_RATIO * dd and dd < DRIFT_MAX_OK_M),
                     "rule": f"max path deviation kinOLC > {DRIFT_RATIO:g} x dynCLC and "
                     f"dynCLC < {DRIFT_MAX_OK_M:g} m",
                     "path_deviation_max_m": {"kinOLC": round(dk, 2), "dynCLC": round(dd, 2),
                                              **{st: round(get("horizontal8", st)["tracking"][
                                                  "path_deviation_max_m"], 2)
                                                 for st in ("dynOLC", "kinCLC")}}})
    # 4. higher dynamics raise errors (Fig. 14: kinOLC and dynCLC)
    pairs = {st: (score(get("horizontal8", st)), score(get("horizontal8-slow", st)))
             for st in ("kinOLC", "dynCLC")}
    findings.append({"id": "higher_dynamics_raise_errors", "reproduced":
                     all(fast > slow for fast, slow in pairs.values()),
                     "rule": "score(12.2 m/s) > score(7.1 m/s) for kinOLC and dynCLC",
                     "scores_m_s2": {st: {"12.2": round(a, 4), "7.1": round(b, 4)}
                                     for st, (a, b) in pairs.items()}})
    # 5. tire sweep
    sweep = {st: {f"{ca / 1000:g}": round(score(get("horizontal8", st, ca)), 4)
                  for ca in SWEEP_C_ALPHA} for st in SETUP_ORDER}
    little = all(abs(score(get("horizontal8", st, 93800.0)) / score(get("horizontal8", st))
                     - 1.0) < LITTLE_CHANGE for st in ("kinCLC", "dynCLC"))
    findings.append({"id": "stiffer_tire_changes_little", "reproduced": little,
                     "rule": f"93.8 kN/rad CLC scores within +-{LITTLE_CHANGE:.0%} of 67 kN/rad",
                     "scores_m_s2": sweep})
    h = "horizontal8"
    cl40 = all(works(get(h, st, 40000.0), h) for st in ("kinCLC", "dynCLC"))
    ol40 = all(works(get(h, st, 40000.0), h) for st in ("kinOLC", "dynOLC"))
    findings.append({"id": "40kN_works_closed_loop_not_open_loop",
                     "reproduced": bool(cl40 and not ol40),
                     "rule": "at 40 kN/rad both CLC work and not both OLC work (works: "
                     f"RMS(Δay) < {WORKS_FRACTION} x RMS(ay_ref))",
                     "ay_rms_m_s2": {st: round(get(h, st, 40000.0)["errors"]["ay"]["rms"], 4)
                                     for st in SETUP_ORDER},
                     "works_threshold_m_s2": round(WORKS_FRACTION * ay_ref_rms[h], 4)})
    cl16 = [works(get(h, st, 16000.0), h) for st in ("kinCLC", "dynCLC")]
    findings.append({"id": "16kN_fails_even_closed_loop", "reproduced": not any(cl16),
                     "rule": "at 16 kN/rad neither CLC works",
                     "ay_rms_m_s2": {st: round(get(h, st, 16000.0)["errors"]["ay"]["rms"], 4)
                                     for st in SETUP_ORDER},
                     "works_threshold_m_s2": round(WORKS_FRACTION * ay_ref_rms[h], 4)})
    return findings


def comparison_table(runs: list[dict[str, Any]]) -> str:
    """The printed comparison table (markdown)."""
    lines = ["| scenario | c_alpha kN/rad | setup | RMS Δax | RMS Δay | RMS Δψ̈ | p95 \\|Δay\\| | "
             "max path dev m | score | perception score | false cue s fx/fy/φ̇/θ̇/ψ̇ |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        m = r["metrics"]
        e = m["errors"]
        lines.append(
            f"| {r['scenario']} | {r['cornering_stiffness_n_per_rad'] / 1000:g} | {r['setup']} "
            f"| {e['ax']['rms']:.3f} | {e['ay']['rms']:.3f} | {e['yaw_acc']['rms']:.3f} | "
            f"{e['ay']['p95_abs']:.3f} | {m['tracking']['path_deviation_max_m']:.1f} | "
            f"{score(m):.3f} | {report_cells(m)} |")
    return "\n".join(lines)


def _cdf_figure(rows: list[dict[str, Any]], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for r in rows:
        s = r["signals"]
        for a, (key, unit) in zip(axes, (("ax", "m/s²"), ("ay", "m/s²"),
                                         ("yaw_acc", "rad/s²")), strict=True):
            e = np.sort(np.abs(np.asarray(s[f"{key}_ref"]) - np.asarray(s[key])))
            a.plot(e, np.linspace(0, 100, e.shape[0]), label=r["label"])
            a.set_xlabel(f"|Δ{key}| [{unit}]")
            a.set_ylabel("CDF [%]")
            a.grid(True)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _time_figure(rows: list[dict[str, Any]], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 3 * len(rows)), sharex=True)
    for a, r in zip(np.atleast_1d(axes), rows, strict=True):
        s = r["signals"]
        a.plot(s["t"], s["ay_ref"], label="ay reference")
        a.plot(s["t"], s["ay"], label=f"ay {r['label']}", alpha=0.8)
        a.set_ylabel("ay [m/s²]")
        a.grid(True)
        a.legend(loc="upper right", fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def reproduce(out_dir: Path, *, workers: int | None = None,
              progress: bool = True) -> dict[str, Any]:
    """Run the comparison and write report.json, report.md and the figures."""
    from wmds_service.outputs import atomic_write

    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = reproduce_jobs()
    rows = run_sweep(jobs, workers=workers, progress=progress)
    failed = [r for r in rows if "error" in r]
    if failed:
        raise RuntimeError(f"{len(failed)} runs failed: {failed[0]['error']}")
    runs = []
    ay_ref_rms: dict[str, float] = {}
    for job, r in zip(jobs, rows, strict=True):
        scale = float(job.params.get("tire.cornering_stiffness_scale", 1.0))
        runs.append({"scenario": r["scenario"], "setup": r["setup"],
                     "cornering_stiffness_n_per_rad": NOMINAL_C_ALPHA * scale,
                     "metrics": r["metrics"]})
        if "signals" in r:
            ay_ref_rms[r["scenario"]] = _ay_ref_rms(r["signals"])
            r["label"] = r["setup"] if r["scenario"] != "horizontal8-slow" else (
                f"{r['setup']} 7.1 m/s")
    findings = evaluate(runs, ay_ref_rms)
    report = {"runs": runs, "findings": findings,
              "score_definition": "RMS(dax) + RMS(day) + 1 m * RMS(dyaw_acc) [m/s^2]",
              "perception_score_definition": "sum over fx, fy, roll_rate, pitch_rate, yaw_rate "
              "of RMS(perceived vehicle - perceived simulator) / detection threshold"}
    with atomic_write(out_dir / "report.json") as fh:
        json.dump(report, fh, indent=2)
    sig = {(r["scenario"], r["setup"]): r for r in rows if "signals" in r}
    _cdf_figure([sig[("tjunction", st)] for st in SETUP_ORDER],
                "T-junction: error CDF (paper Fig. 11)", out_dir / "fig11_tjunction_cdf.png")
    _cdf_figure([sig[("horizontal8", st)] for st in SETUP_ORDER],
                "horizontal-8 12.2 m/s: error CDF (paper Fig. 12)",
                out_dir / "fig12_horizontal8_cdf.png")
    _time_figure([sig[("horizontal8", "kinOLC")], sig[("horizontal8", "dynOLC")]],
                 "horizontal-8: kinOLC vs dynOLC (paper Fig. 13)",
                 out_dir / "fig13_kin_vs_dyn_olc.png")
    for st in ("kinOLC", "dynCLC"):
        sig[("horizontal8", st)]["label"] = f"{st} 12.2 m/s"
    _cdf_figure([sig[(sc, st)] for st in ("kinOLC", "dynCLC")
                 for sc in ("horizontal8", "horizontal8-slow")],
                "horizontal-8 at 12.2 vs 7.1 m/s (paper Fig. 14)",
                out_dir / "fig14_speed_cdf.png")
    table = comparison_table(runs)
    md = ["# Reproduction of Betz et al. 2013, §4", "",
          "Tilt coordination and washout off (paper §4). Score = RMS(Δax) + RMS(Δay) + "
          "1 m·RMS(Δψ̈) [m/s²]; Δ = reference − simulated (eq. 9-11). Perception score: "
          "Σ over the five vestibular channels of the perceived RMS error in multiples of "
          "the detection threshold; false cue s per channel (README, metrics.json).", "",
          table, "",
          "## Findings", ""]
    for f in findings:
        mark = "reproduced" if f["reproduced"] else "NOT reproduced"
        nums = {k: v for k, v in f.items() if k not in ("id", "reproduced", "rule")}
        md.append(f"- **{f['id']}**: {mark} — rule: {f['rule']}; numbers: "
                  f"`{json.dumps(nums)}`")
    md += ["", "## Figures", "", "![Fig. 11](fig11_tjunction_cdf.png)",
           "![Fig. 12](fig12_horizontal8_cdf.png)", "![Fig. 13](fig13_kin_vs_dyn_olc.png)",
           "![Fig. 14](fig14_speed_cdf.png)", ""]
    with atomic_write(out_dir / "report.md") as fh:
        fh.write("\n".join(md))
    return {"report": report, "table": table}
