"""Which crawl measure of issue #11 costs the RMS error, and when (session 5 measurement).

    PYTHONPATH=. .venv/bin/python benchmarks/rms_attribution.py [--scenarios a,b] [--setup dynCLC]
                                                               [--windows 6] [--no-subsets]

Per scenario (default: the three that miss the RMS condition of ``urban_jerk.py --resolve``):

* **subsets**: the RMS errors of ax, ay and the yaw acceleration with every subset of the
  four crawl measures switched on (:data:`urban_jerk.BEFORE_PARAMS` lists them, each at its
  default value when on), as changes against before (all off); the full set is "after";
* **windows**: for each channel that misses (after more than :data:`urban_jerk.RMS_TOLERANCE`
  above before), the 1 s windows holding the largest shares of the extra squared error
  sum(e_after^2 - e_before^2) (the shares of all windows add up to 100 %; negative: the
  window is better after), with what the platform does there in the after run: the base speed
  ``hypot(D.VX_EST, D.VY_EST)`` range, the largest steer gap ``D.STEER_MIS``, the time the
  re-alignment gate is more than half closed, the mean ax, ay integral-gain factor
  (``speed / pi.ki_full_speed_m_s`` times the gate, as ``feedback.pi_rejection``), and the
  share the speed schedule alone gives in the same window.

e = reference - simulated (``SimulationResult.perceived``), as ``metrics.error_stats``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from urban_jerk import BEFORE_PARAMS, RMS_TOLERANCE  # noqa: E402

from wmds_service.control.layout import D  # noqa: E402
from wmds_service.control.params import load_control_params  # noqa: E402
from wmds_service.runner import prepare_job, run_job  # noqa: E402

MISSES = ("sumo-right-turn", "sumo-pull-out", "sumo-stop-and-go")
CHANNELS = ("ax", "ay", "yaw_acc")
SHORT = {"pi.ki_full_speed_m_s": "schedule", "mc.spin_damping_n_s_m": "spin",
         "mc.steer_jerk_limit_m_s3": "steer bound", "pi.realign_angle_rad": "gate"}
WINDOW_S = 1.0


def _default(key: str) -> float:
    sec, name = key.split(".")
    return float(getattr(getattr(load_control_params(), sec), name))


def run_errors(scenario: str, setup: str, params: dict[str, Any]) -> dict[str, np.ndarray]:
    """The error series of one run and the platform signals the windows report."""
    result, _ = run_job(prepare_job(scenario, setup, params=params))
    ax, ay, yz = result.perceived()
    n = ax.shape[0]
    ref = result.reference
    d = result.diagnostics
    return {"t": result.t_s[:n], "ax": ref.ax_m_s2[:n] - ax, "ay": ref.ay_m_s2[:n] - ay,
            "yaw_acc": ref.yaw_acc_rad_s2[:n] - yz,
            "speed": np.hypot(d[:, D.VX_EST], d[:, D.VY_EST]).astype(np.float64),
            "mis": d[:, D.STEER_MIS].astype(np.float64)}


def rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e * e)))


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def windows(before: dict[str, np.ndarray], after: dict[str, np.ndarray],
            schedule_only: dict[str, np.ndarray], ch: str, count: int) -> list[dict[str, float]]:
    """The ``count`` 1 s windows with the largest |share| of the extra squared error."""
    t = after["t"]
    extra = after[ch] ** 2 - before[ch] ** 2
    extra_s = schedule_only[ch] ** 2 - before[ch] ** 2
    total = float(extra.sum())
    dt = float(t[1] - t[0])
    angle = _default("pi.realign_angle_rad")
    gate = 1.0 - _smoothstep(after["mis"] / angle)
    ks = np.minimum(after["speed"] / _default("pi.ki_full_speed_m_s"), 1.0) * gate
    rows = []
    for k in range(int(np.ceil(t[-1] / WINDOW_S))):
        m = (t >= k * WINDOW_S) & (t < (k + 1) * WINDOW_S)
        if not m.any():
            continue
        rows.append({"t0": k * WINDOW_S, "share": float(extra[m].sum()) / total,
                     "share_schedule": float(extra_s[m].sum()) / total,
                     "v_min": float(after["speed"][m].min()),
                     "v_max": float(after["speed"][m].max()),
                     "mis_max": float(after["mis"][m].max()),
                     "gate_closed_s": float((gate[m] < 0.5).sum()) * dt,
                     "ki_factor": float(ks[m].mean()),
                     "rms_before": rms(before[ch][m]), "rms_after": rms(after[ch][m])})
    rows.sort(key=lambda r: -abs(r["share"]))
    return sorted(rows[:count], key=lambda r: r["t0"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setup", default="dynCLC")
    ap.add_argument("--scenarios", default=",".join(MISSES))
    ap.add_argument("--windows", type=int, default=6, help="windows listed per channel")
    ap.add_argument("--no-subsets", action="store_true", help="only the windows")
    a = ap.parse_args(argv)
    on = {k: _default(k) for k in BEFORE_PARAMS}
    for name in a.scenarios.split(","):
        before = run_errors(name, a.setup, BEFORE_PARAMS)
        after = run_errors(name, a.setup, {})
        sched = run_errors(name, a.setup, {**BEFORE_PARAMS,
                                           "pi.ki_full_speed_m_s": on["pi.ki_full_speed_m_s"]})
        print(f"\n## {name}\n")
        if not a.no_subsets:
            print("| measures on | Δ RMS ax | Δ RMS ay | Δ RMS ψ̈ |\n|---|---|---|---|")
            for r in range(1, len(on) + 1):
                for combo in itertools.combinations(on, r):
                    run = run_errors(name, a.setup, {**BEFORE_PARAMS,
                                                     **{k: on[k] for k in combo}})
                    cells = " | ".join(f"{100 * (rms(run[c]) / rms(before[c]) - 1):+.1f} %"
                                       for c in CHANNELS)
                    print(f"| {' + '.join(SHORT[k] for k in combo)} | {cells} |", flush=True)
        for ch in CHANNELS:
            if rms(after[ch]) <= (1.0 + RMS_TOLERANCE) * rms(before[ch]):
                continue
            print(f"\n{name} {ch}: RMS before {rms(before[ch]):.4f}, after {rms(after[ch]):.4f}, "
                  f"schedule alone {rms(sched[ch]):.4f}\n")
            print("| window s | share of the extra e² | schedule alone | base speed m/s | "
                  "steer gap max rad | gate < 0.5 s | Ki factor | RMS before / after |\n"
                  "|---|---|---|---|---|---|---|---|")
            for w in windows(before, after, sched, ch, a.windows):
                print(f"| {w['t0']:.0f}–{w['t0'] + WINDOW_S:.0f} | {100 * w['share']:+.0f} % | "
                      f"{100 * w['share_schedule']:+.0f} % | {w['v_min']:.2f}–{w['v_max']:.2f} | "
                      f"{w['mis_max']:.3f} | {w['gate_closed_s']:.2f} | {w['ki_factor']:.2f} | "
                      f"{w['rms_before']:.3f} / {w['rms_after']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
