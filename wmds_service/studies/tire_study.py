"""Tire study (paper §4.3, over a regression suite's scenarios): which tire a WMDS needs.

Every case of a suite (:mod:`wmds_service.regress.suite`, ``paper`` or ``urban``) runs once
with each tire (``tire.file`` = the tire, the case's other parameters kept) in the sweep pool
(:func:`wmds_service.studies.sweep.run_sweep`). Per run the study keeps the acceleration
errors (RMS of Δax, Δay, Δψ̈ and the reproduce score), the perception score
(:func:`wmds_service.perception.score`), the friction utilisation of the tires (max and 95th
percentile of |F|/Fz), the electrical energy, and whether the tire *works* there.

A tire **stops working** in a case (the measure of reproduce's 40 kN/rad finding, paper §4.3,
taken over both horizontal axes so that straight-line cases count too) if the run fails or has
a non-finite state or output, or if its planar acceleration error exceeds a quarter of the
reference's: ``sqrt(RMS(Δax)² + RMS(Δay)²) > WORKS_FRACTION sqrt(RMS(ax_ref)² + RMS(ay_ref)²)``
and the horizontal detection threshold (the larger of the fx, fy thresholds of
:class:`wmds_service.perception.Threshold`, Benson et al. 1986: 0.063 m/s²; below it nobody
feels the error, which matters for cases that barely accelerate). For a horizontal-8
(ax_ref ≈ 0) this is reproduce's ``RMS(Δay) > RMS(ay_ref) / 4``.

Ranking: fewer cases where the tire stops working first, then the lower mean perception score
over the cases, then the lower mean reproduce score.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.studies.sweep import SweepJob, run_sweep

WORKS_FRACTION = 0.25  # reproduce.WORKS_FRACTION: paper §4.3 "works"
SIGNAL_EVERY = 10  # reference signals at 100 Hz for RMS(a_ref)
WMDS_TIRE = "wmds_pac2002.tir"


@dataclass(frozen=True, slots=True, kw_only=True)
class StudyTire:
    """One tire of the study: ``file`` as ``tire.file`` takes it, ``label`` for the tables."""

    label: str
    file: str


def study_tires(files: Sequence[str]) -> list[StudyTire]:
    """Tires from ``--tire`` values (shipped names or paths), labelled by the file stem
    (``stem#2`` if two files share a stem). Default (no files): every shipped tire."""
    from plant.plant_tire import shipped_tires
    from wmds_service.errors import InputError

    names = list(files) or list(shipped_tires())
    out: list[StudyTire] = []
    seen: dict[str, int] = {}
    for f in names:
        if f in (t.file for t in out):
            raise InputError("--tire", f"'{f}' given twice")
        stem = Path(f).stem
        seen[stem] = seen.get(stem, 0) + 1
        out.append(StudyTire(label=stem if seen[stem] == 1 else f"{stem}#{seen[stem]}", file=f))
    return out


def study_jobs(suite: Any, tires: Sequence[StudyTire], *, duration_s: float | None = None,
               out_root: Path | None = None, fixed: Mapping[str, Any] | None = None
               ) -> list[SweepJob]:
    """One job per (tire, scenario case of ``suite``); ``duration_s`` caps each case, ``fixed``
    parameters (``--set``) apply to every run (a case's own parameters win over them)."""
    jobs = []
    for tire in tires:
        for c in suite.cases:
            if c.scenario is None:
                continue  # uploaded-trajectory cases do not run in the pool
            dur = c.duration_s
            if duration_s is not None:
                dur = duration_s if dur is None else min(dur, duration_s)
            out = None
            if out_root is not None:
                out = str(out_root / "runs" / tire.label / c.name.replace("/", "__"))
            jobs.append(SweepJob(scenario=c.scenario, setup=c.setup,
                                 params={**(fixed or {}), **c.params, "tire.file": tire.file},
                                 duration_s=dur,
                                 keep_signals=SIGNAL_EVERY, out_dir=out,
                                 allow_tire_paths=True))
    return jobs


def _rms(values: Sequence[float]) -> float:
    a = np.asarray(values, dtype=np.float64)
    return float(np.sqrt(np.mean(a * a))) if a.size else 0.0


def detection_floor_m_s2() -> float:
    """The horizontal detection threshold (m/s²): max of the fx, fy thresholds."""
    from wmds_service.perception import load_perception_params

    th = load_perception_params().threshold
    return max(th.fx_m_s2, th.fy_m_s2)


def evaluate_run(row: Mapping[str, Any], floor_m_s2: float) -> dict[str, Any]:
    """The study's numbers of one sweep row, and whether the tire works there (errors up to
    ``floor_m_s2`` always work)."""
    if "error" in row:
        return {"finite": False, "works": False, "failure": str(row["error"])}
    m = row["metrics"]
    e = m["errors"]
    a = m["actuators"]
    sig = row["signals"]
    ref_rms = math.hypot(_rms(sig["ax_ref"]), _rms(sig["ay_ref"]))
    err_rms = math.hypot(e["ax"]["rms"], e["ay"]["rms"])
    rec: dict[str, Any] = {
        "finite": bool(m["finite"]),
        "ax_rms_m_s2": e["ax"]["rms"], "ay_rms_m_s2": e["ay"]["rms"],
        "yaw_acc_rms_rad_s2": e["yaw_acc"]["rms"],
        "score_m_s2": e["ax"]["rms"] + e["ay"]["rms"] + 1.0 * e["yaw_acc"]["rms"],
        "perception_score": m["perception"]["score"],
        "friction_utilization_max": a["friction_utilization_max"],
        "friction_utilization_p95": a["friction_utilization_p95"],
        "energy_j": a["energy_j"],
        "planar_error_rms_m_s2": err_rms, "planar_ref_rms_m_s2": ref_rms,
    }
    numbers = [v for k, v in rec.items() if k != "finite"]
    if not rec["finite"] or not all(math.isfinite(v) for v in numbers):
        rec["works"] = False
        rec["failure"] = "non-finite state or output"
    elif err_rms > max(WORKS_FRACTION * ref_rms, floor_m_s2):
        rec["works"] = False
        rec["failure"] = (f"RMS planar error {err_rms:.3g} > {WORKS_FRACTION:g} x RMS reference "
                          f"{ref_rms:.3g} m/s^2 (and > {floor_m_s2:g})")
    else:
        rec["works"] = True
    return rec


def _mean(values: Sequence[float]) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def rank_tires(records: Sequence[Mapping[str, Any]], tires: Sequence[StudyTire]
               ) -> list[dict[str, Any]]:
    """One summary per tire, best first (module docstring: the ranking rule)."""
    out = []
    for t in tires:
        rs = [r for r in records if r["tire"] == t.label]
        ok = [r for r in rs if r["finite"]]
        out.append({
            "tire": t.label, "file": t.file, "runs": len(rs),
            "stops_working": sum(1 for r in rs if not r["works"]),
            "stops_working_cases": [r["case"] for r in rs if not r["works"]],
            "perception_score_mean": _mean([r["perception_score"] for r in ok]),
            "score_mean_m_s2": _mean([r["score_m_s2"] for r in ok]),
            "ay_rms_mean_m_s2": _mean([r["ay_rms_m_s2"] for r in ok]),
            "friction_utilization_max": max((r["friction_utilization_max"] for r in ok),
                                            default=None),
            "energy_mean_j": _mean([r["energy_j"] for r in ok]),
        })
    inf = math.inf
    out.sort(key=lambda s: (s["stops_working"],
                            s["perception_score_mean"] if s["perception_score_mean"] is not None
                            else inf,
                            s["score_mean_m_s2"] if s["score_mean_m_s2"] is not None else inf))
    for i, s in enumerate(out, start=1):
        s["rank"] = i
    return out


def tire_facts(tire: StudyTire, fixed: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Version, nominal load, radius and the MC's c_alpha of a study tire (at the WMDS's
    static wheel load, with the ``tire.*`` / ``mass.*`` keys of ``fixed``)."""
    from plant.params import load_plant_params
    from plant.plant_tire import load_file_tire
    from plant.tire import cornering_stiffness
    from wmds_service.control.params import load_control_params, mc_cornering_stiffness_n_rad

    plant_keys = {k: v for k, v in (fixed or {}).items() if k.split(".")[0] in ("tire", "mass")}
    plant = load_plant_params(overrides={**plant_keys, "tire.file": tire.file})
    t = load_file_tire(plant)
    return {"version": t.version, "fnomin_n": t.fnomin_n, "unloaded_radius_m": t.unloaded_radius_m,
            "cornering_stiffness_static_n_rad": float(cornering_stiffness(
                t, plant.static_wheel_load_n)),
            "mc_c_alpha_n_rad": mc_cornering_stiffness_n_rad(load_control_params(), plant),
            "static_wheel_load_n": plant.static_wheel_load_n}


def _fmt(v: Any, spec: str = ".3f") -> str:
    return "—" if v is None else format(v, spec)


def report_markdown(suite_name: str, facts: Mapping[str, Mapping[str, Any]],
                    ranking: Sequence[Mapping[str, Any]],
                    records: Sequence[Mapping[str, Any]], duration_s: float | None,
                    floor_m_s2: float, fixed: Mapping[str, Any] | None = None) -> str:
    """report.md: the tires, the ranking, the per-case table and where a tire stops working."""
    md = [f"# Tire study: suite `{suite_name}`", "",
          "Each case of the suite runs with each tire (`tire.file`), the case's other parameters "
          "kept" + (f", at most {duration_s:g} s per case" if duration_s else "") + ". "
          "Score = RMS(Δax) + RMS(Δay) + 1 m·RMS(Δψ̈) [m/s²]; perception score: Σ over the "
          "vestibular channels of RMS perceived error / detection threshold; friction use: "
          "|F|/Fz of the most used tire. A tire **stops working** in a case if the run fails, "
          "is non-finite, or sqrt(RMS(Δax)²+RMS(Δay)²) > "
          f"{WORKS_FRACTION:g}·sqrt(RMS(ax_ref)²+RMS(ay_ref)²) and > the horizontal "
          f"detection threshold {floor_m_s2:g} m/s² (paper §4.3, reproduce's 40 kN/rad rule "
          "over both axes). A case's `tire.cornering_stiffness_scale` (the paper suite's "
          "horizontal8@16kN ... cases) scales each tire's own stiffness and the MC's c_alpha "
          "with it; the kN in those names are of the WMDS tire."
          + (" Parameters of every run: " + ", ".join(f"`{k}={v}`" for k, v in fixed.items())
             + "." if fixed else ""), "",
          "## Tires", "",
          "| tire | version | FNOMIN [N] | R0 [m] | Kya at static load [kN/rad] | MC c_alpha "
          "[kN/rad] |", "|---|---|---|---|---|---|"]
    for label, f in facts.items():
        md.append(f"| {label} | {f['version']} | {f['fnomin_n']:.0f} | "
                  f"{f['unloaded_radius_m']:.3f} | "
                  f"{f['cornering_stiffness_static_n_rad'] / 1000:.1f} | "
                  f"{f['mc_c_alpha_n_rad'] / 1000:.1f} |")
    md += ["", "## Ranking", "",
           "| rank | tire | stops working | mean perception score | mean score [m/s²] | "
           "mean RMS Δay [m/s²] | max friction use | mean energy [kJ] |",
           "|---|---|---|---|---|---|---|---|"]
    for s in ranking:
        energy = None if s["energy_mean_j"] is None else s["energy_mean_j"] / 1000
        md.append(f"| {s['rank']} | {s['tire']} | {s['stops_working']} / {s['runs']} | "
                  f"{_fmt(s['perception_score_mean'], '.2f')} | {_fmt(s['score_mean_m_s2'])} | "
                  f"{_fmt(s['ay_rms_mean_m_s2'])} | {_fmt(s['friction_utilization_max'], '.2f')}"
                  f" | {_fmt(energy, '.1f')} |")
    md += ["", "## Where a tire stops working", ""]
    stopped = [r for r in records if not r["works"]]
    if not stopped:
        md.append("Every tire works in every case.")
    for r in stopped:
        md.append(f"- {r['tire']}, {r['case']}: {r['failure']}")
    md += ["", "## Every run", "",
           "| case | tire | score [m/s²] | RMS Δax | RMS Δay | RMS Δψ̈ | perception | "
           "friction max / p95 | energy [kJ] | works |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(records, key=lambda r: (r["case"], r["tire"])):
        if "score_m_s2" not in r:
            md.append(f"| {r['case']} | {r['tire']} | — | — | — | — | — | — | — | no |")
            continue
        md.append(f"| {r['case']} | {r['tire']} | {r['score_m_s2']:.3f} | "
                  f"{r['ax_rms_m_s2']:.3f} | {r['ay_rms_m_s2']:.3f} | "
                  f"{r['yaw_acc_rms_rad_s2']:.3f} | {r['perception_score']:.2f} | "
                  f"{r['friction_utilization_max']:.2f} / {r['friction_utilization_p95']:.2f} | "
                  f"{r['energy_j'] / 1000:.1f} | {'yes' if r['works'] else 'no'} |")
    md += ["", "## Figures", "", "![scores](scores.png)", "![friction](friction.png)",
           "![energy](energy.png)", ""]
    return "\n".join(md)


def _bar_figure(records: Sequence[Mapping[str, Any]], tires: Sequence[StudyTire], key: str,
                ylabel: str, title: str, path: Path, scale: float = 1.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({r["case"] for r in records})
    width = 0.8 / max(len(tires), 1)
    fig, ax = plt.subplots(figsize=(min(16.0, max(6.0, 0.55 * len(cases))), 4.8))
    x = np.arange(len(cases))
    for i, t in enumerate(tires):
        by_case = {r["case"]: r for r in records if r["tire"] == t.label}
        vals = [by_case[c].get(key, math.nan) * scale if c in by_case else math.nan
                for c in cases]
        ax.bar(x + (i - (len(tires) - 1) / 2) * width, vals, width, label=t.label)
    ax.set_xticks(x, cases, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tire_study(suite_arg: str, tire_files: Sequence[str], out_dir: Path, *,
               duration_s: float | None = None, workers: int | None = None,
               progress: bool = True, fixed: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run the study and write ``report.md``, ``tire_study.json`` and the figures.

    Parameters
    ----------
    suite_arg : str
        A shipped suite name (``paper``, ``urban``) or a suite file.
    tire_files : sequence of str
        ``tire.file`` values: shipped names or paths (empty: every shipped tire).
    out_dir : Path
        Output folder (created).
    duration_s : float, optional
        Cap of each case's simulated duration (s).
    workers : int, optional
        Pool processes (default: CPUs).
    fixed : mapping, optional
        Parameters of every run (e.g. ``{"solver.dt_s": 0.00025}``); not ``tire.file``.

    Returns
    -------
    dict
        The content of ``tire_study.json``: ``tires`` (facts), ``ranking``, ``runs``.

    Raises
    ------
    wmds_service.errors.InputError
        Unknown suite, a bad suite file, or a tire that does not read (file, line, key), before
        anything runs.
    """
    from wmds_service.errors import InputError
    from wmds_service.outputs import atomic_write
    from wmds_service.regress.suite import SuiteError, load_suite, resolve_suite
    from wmds_service.runner import validate_job

    try:
        suite = load_suite(resolve_suite(suite_arg))
    except SuiteError as exc:
        raise InputError("--suite", str(exc)) from exc
    if fixed and "tire.file" in fixed:
        raise InputError("--set", "tire.file is set by --tire")
    tires = study_tires(tire_files)
    facts = {}
    for t in tires:
        try:
            facts[t.label] = tire_facts(t, fixed)
        except ValueError as exc:  # ParameterError: the file, line and key
            raise InputError("--tire", str(exc)) from exc
    jobs = study_jobs(suite, tires, duration_s=duration_s, out_root=out_dir, fixed=fixed)
    for job in jobs:  # names and values, before starting workers
        validate_job(job.scenario, job.setup, job.duration_s, job.params, allow_tire_paths=True)
    rows = run_sweep(jobs, workers=workers, progress=progress)
    cases = [c for c in suite.cases if c.scenario is not None]
    records = []
    floor = detection_floor_m_s2()
    for k, row in enumerate(rows):
        t, c = tires[k // len(cases)], cases[k % len(cases)]
        records.append({"tire": t.label, "case": c.name, "scenario": c.scenario,
                        "setup": c.setup, "params": dict(c.params), **evaluate_run(row, floor)})
    ranking = rank_tires(records, tires)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"suite": suite.name, "duration_cap_s": duration_s, "fixed": dict(fixed or {}),
           "works_rule": f"finite and sqrt(RMS(dax)^2+RMS(day)^2) <= max({WORKS_FRACTION} x "
           f"sqrt(RMS(ax_ref)^2+RMS(ay_ref)^2), {floor} m/s^2)",
           "tires": facts, "ranking": ranking, "runs": records}
    with atomic_write(out_dir / "tire_study.json") as fh:
        json.dump(_finite(doc), fh, indent=2, allow_nan=False)
    _bar_figure(records, tires, "score_m_s2", "score [m/s²]",
                "Acceleration error score per case and tire", out_dir / "scores.png")
    _bar_figure(records, tires, "friction_utilization_max", "max |F|/Fz [-]",
                "Friction utilisation per case and tire", out_dir / "friction.png")
    _bar_figure(records, tires, "energy_j", "energy [kJ]", "Electrical energy per case and tire",
                out_dir / "energy.png", scale=1e-3)
    with atomic_write(out_dir / "report.md") as fh:
        fh.write(report_markdown(suite.name, facts, ranking, records, duration_s, floor,
                                 fixed))
    return doc


def _finite(v: Any) -> Any:
    """``v`` with non-finite floats as None (JSON has no NaN)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Mapping):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v
