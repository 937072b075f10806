"""Jerk of what the driver gets on the traffic scenarios (issue #11 part 3).

    PYTHONPATH=. .venv/bin/python benchmarks/urban_jerk.py [--setup dynCLC] [--set key=value ...]
                                                           [--scenarios a,b] [--json out.json]
                                                           [--resolve] [--perturb]

For each SUMO and highway-env scenario: the reference's ``jerk_p99_abs`` (as in
``metrics.json``: ``wmds_service.scenarios.path_reference.reference_quality``), the same 2-D
jerk ``hypot(d ax/dt, d ay/dt)`` (central differences on the step grid) of the simulated
ax, ay the driver gets (``SimulationResult.perceived``: the platform's true CG acceleration
plus the tilt's gravity component), its p99 and max, the target ``2 ref + 1`` and the RMS
errors of ax, ay and the yaw acceleration (``metrics.error_stats``), all from the
``simulate()`` result arrays of a default run (``runner.prepare_job`` / ``run_job``), plus
``perception.score`` and the false-cue seconds per perception channel (``metrics.json``).

``--resolve`` runs every scenario twice, before (:data:`BEFORE_PARAMS`: every crawl measure
of issue #11 switched off, which reproduces the code before the jolt work:
``results/urban_jerk_before.json``) and after (the defaults plus ``--set``), and prints the
issue's resolve table with the RMS changes against before and the target check
(jerk p99 <= 2 ref + 1 and every RMS error at most 5 % above before).

``--perturb`` asks how firmly that check stands: it repeats the after runs with each of
:data:`PERTURB_KEYS` moved by -1 % and +1 % (one at a time, from its value in the defaults or
``--set``), before kept as it is, and prints per scenario on how many of the runs the jerk
bound and both conditions hold, the jerk p99's range and the range of the worst RMS change.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from wmds_service.cli.command import parse_set
from wmds_service.control.params import load_control_params
from wmds_service.errors import InputError
from wmds_service.runner import prepare_job, run_job
from wmds_service.scenarios import list_scenarios

JERK_TARGET_FACTOR = 2.0  # issue #11: simulated p99 <= 2 x reference p99 + 1 m/s^3
JERK_TARGET_OFFSET_M_S3 = 1.0
RMS_TOLERANCE = 0.05  # issue #11: RMS errors at most 5 % worse than before the jolt work
PERCEPTION_CHANNELS = ("fx", "fy", "roll_rate", "pitch_rate", "yaw_rate")
# the crawl measures of issue #11 off: the control chain as before the jolt work
BEFORE_PARAMS: dict[str, Any] = {"pi.ki_full_speed_m_s": 0.0, "mc.spin_damping_n_s_m": 0.0,
                                 "mc.steer_jerk_limit_m_s3": 0.0, "pi.realign_angle_rad": 0.0,
                                 "mc.tire_offset_feedforward": 0, "mc.steer_lag_gain": 0.0,
                                 "mc.crawl_misalign_jerk_m_s3": 0.0}


# --perturb: the washout's time constants and the tilt tracker's rate bound, each moved by
# PERTURB_STEP: parameters whose exact values no source fixes (control_default.toml:
# "assumption" / perception threshold), so a figure that flips under them is not a finding
PERTURB_KEYS = ("washout.tau_v_s", "washout.tau_d_s", "tilt.max_rate_rad_s")
PERTURB_STEP = 0.01


def perturbed_params(params: dict[str, Any], keys: tuple[str, ...] = PERTURB_KEYS,
                     step: float = PERTURB_STEP) -> list[dict[str, Any]]:
    """``params`` itself, then for each of ``keys`` a copy with that key at (1 - step) and
    (1 + step) times its value (the value in ``params``, else the default)."""
    control = load_control_params(overrides={k: v for k, v in params.items()
                                             if "." in k and not k.startswith("workspace.")})
    out = [dict(params)]
    for key in keys:
        sec, name = key.split(".")
        value = float(getattr(getattr(control, sec), name))
        for f in (1.0 - step, 1.0 + step):
            out.append({**params, key: value * f})
    return out


def robustness(name: str, setup: str, params: dict[str, Any],
               before: dict[str, Any]) -> dict[str, Any]:
    """The resolve check of one scenario over :func:`perturbed_params` (``before`` its row
    at :data:`BEFORE_PARAMS`): counts, the jerk p99's range and the worst RMS changes."""
    rows = [resolve_row(before, measure(name, setup, p)) for p in perturbed_params(params)]
    worst = [max(r["rms_change"].values()) for r in rows]
    p99 = [r["after"]["sim_jerk_p99"] for r in rows]
    return {"scenario": name, "runs": len(rows), "jerk_ok": sum(r["jerk_ok"] for r in rows),
            "ok": sum(r["ok"] for r in rows), "p99_min": min(p99), "p99_max": max(p99),
            "target": rows[0]["after"]["target"], "worst_rms_min": min(worst),
            "worst_rms_max": max(worst)}


def planar_jerk(ax: np.ndarray, ay: np.ndarray, dt_s: float) -> np.ndarray:
    """hypot(d ax/dt, d ay/dt) by central differences (the reference's definition)."""
    return np.hypot(np.gradient(ax, dt_s), np.gradient(ay, dt_s))


def traffic_scenarios() -> list[str]:
    return [s.name for s in list_scenarios() if s.source in ("sumo", "highway-env")]


def measure(scenario: str, setup: str, params: dict[str, Any]) -> dict[str, Any]:
    """The jerk and error figures of one run."""
    job = prepare_job(scenario, setup, params=params)
    result, metrics = run_job(job)
    ax, ay, _ = result.perceived()
    j = planar_jerk(ax, ay, result.plant_params.solver.dt_s)
    ref_p99 = metrics["reference"]["jerk_p99_abs"]
    p99 = float(np.percentile(j, 99.0))
    e = metrics["errors"]
    return {
        "scenario": scenario,
        "ref_jerk_p99": ref_p99,
        "sim_jerk_p99": p99,
        "sim_jerk_max": float(j.max()),
        "target": JERK_TARGET_FACTOR * ref_p99 + JERK_TARGET_OFFSET_M_S3,
        "ok": p99 <= JERK_TARGET_FACTOR * ref_p99 + JERK_TARGET_OFFSET_M_S3,
        "rms_ax": e["ax"]["rms"],
        "rms_ay": e["ay"]["rms"],
        "rms_yaw_acc": e["yaw_acc"]["rms"],
        "perception_score": metrics["perception"]["score"],
        "false_cue_s": {ch: metrics["perception"][ch]["false_cue_s"]
                        for ch in PERCEPTION_CHANNELS},
    }


RMS_KEYS = ("rms_ax", "rms_ay", "rms_yaw_acc")


def resolve_row(before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    """One scenario's before/after comparison: RMS changes [fraction] and the target check."""
    change = {k: after[k] / before[k] - 1.0 if before[k] > 0.0 else 0.0 for k in RMS_KEYS}
    rms_ok = all(v <= RMS_TOLERANCE for v in change.values())
    return {"scenario": after["scenario"], "before": before, "after": after,
            "rms_change": change, "jerk_ok": after["ok"], "rms_ok": rms_ok,
            "ok": after["ok"] and rms_ok}


def print_resolve(rows: list[dict[str, Any]]) -> None:
    print(f"{'scenario':19s} {'ref p99':>7s} {'p99 before':>10s} {'p99 after':>9s} "
          f"{'target':>6s} {'d ax':>6s} {'d ay':>6s} {'d yaw':>6s} {'score b/a':>11s} "
          f"{'false cue s b/a':>15s} ok")
    for r in rows:
        b, a, ch = r["before"], r["after"], r["rms_change"]
        fb = sum(b["false_cue_s"].values())
        fa = sum(a["false_cue_s"].values())
        print(f"{r['scenario']:19s} {a['ref_jerk_p99']:7.2f} {b['sim_jerk_p99']:10.2f} "
              f"{a['sim_jerk_p99']:9.2f} {a['target']:6.2f} {100 * ch['rms_ax']:+5.1f}% "
              f"{100 * ch['rms_ay']:+5.1f}% {100 * ch['rms_yaw_acc']:+5.1f}% "
              f"{b['perception_score']:5.1f}/{a['perception_score']:5.1f} "
              f"{fb:7.1f}/{fa:7.1f} {'yes' if r['ok'] else 'NO'}", flush=True)


def parsed_set(ap: argparse.ArgumentParser, items: list[str]) -> dict[str, Any]:
    """``--set`` items parsed with the CLI's ``parse_set``; a bad item is an argparse error
    naming it (the benchmarks' common handling)."""
    try:
        return parse_set(items)
    except InputError as exc:
        ap.error(str(exc))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setup", default="dynCLC")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--scenarios", default="", help="comma-separated (default: all traffic)")
    ap.add_argument("--json", default="", help="write the rows to this file")
    ap.add_argument("--resolve", action="store_true",
                    help="before (crawl measures off) and after, the issue's resolve table")
    ap.add_argument("--perturb", action="store_true",
                    help="the resolve check with PERTURB_KEYS moved by -1 %% and +1 %% each")
    a = ap.parse_args(argv)
    params = parsed_set(ap, a.set)
    names = a.scenarios.split(",") if a.scenarios else traffic_scenarios()
    if a.perturb:
        rob = [robustness(n, a.setup, params, measure(n, a.setup, BEFORE_PARAMS)) for n in names]
        for r in rob:
            print(f"{r['scenario']:19s} jerk bound {r['jerk_ok']}/{r['runs']}  both {r['ok']}/"
                  f"{r['runs']}  p99 {r['p99_min']:5.2f}-{r['p99_max']:5.2f} (target "
                  f"{r['target']:.2f})  worst RMS change {100 * r['worst_rms_min']:+.0f} .. "
                  f"{100 * r['worst_rms_max']:+.0f} %", flush=True)
        total = sum(r["ok"] for r in rob)
        print(f"both conditions on {total} of {sum(r['runs'] for r in rob)} scenario runs")
        if a.json:
            with open(a.json, "w") as fh:
                json.dump({"setup": a.setup, "params": params, "perturb_keys": PERTURB_KEYS,
                           "perturb_step": PERTURB_STEP, "rows": rob}, fh, indent=1)
        return 0 if all(r["ok"] == r["runs"] for r in rob) else 1
    if a.resolve:
        res = [resolve_row(measure(n, a.setup, BEFORE_PARAMS), measure(n, a.setup, params))
               for n in names]
        print_resolve(res)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump({"setup": a.setup, "params": params, "before_params": BEFORE_PARAMS,
                           "rows": [r["after"] for r in res], "resolve": res}, fh, indent=1)
        return 0 if all(r["ok"] for r in res) else 1
    rows = []
    print(f"{'scenario':20s} {'ref p99':>8s} {'sim p99':>8s} {'sim max':>8s} {'target':>7s} "
          f"{'ok':>3s} {'rms ax':>7s} {'rms ay':>7s} {'rms yaw':>8s}")
    for name in names:
        r = measure(name, a.setup, params)
        rows.append(r)
        print(f"{name:20s} {r['ref_jerk_p99']:8.2f} {r['sim_jerk_p99']:8.2f} "
              f"{r['sim_jerk_max']:8.1f} {r['target']:7.2f} {'yes' if r['ok'] else 'NO':>3s} "
              f"{r['rms_ax']:7.4f} {r['rms_ay']:7.4f} {r['rms_yaw_acc']:8.4f}", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"setup": a.setup, "params": params, "rows": rows}, fh, indent=1)
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
