"""Which branch of the motion control's steer decision each wheel takes at a crawl, and where
runs that differ by a parameter nudge part (issue #11/#15 measurements, session 4).

    WMDS_NO_JIT=1 PYTHONPATH=. .venv/bin/python benchmarks/crawl_trace.py SCENARIO [--setup dynCLC]
                                          [--set key=value ...] [--window T0,T1] [--every 50]
    PYTHONPATH=. .venv/bin/python benchmarks/crawl_trace.py SCENARIO --diverge [--set ...]

Trace (needs ``WMDS_NO_JIT=1``: the kernels then run as Python and
``motion_control.wheel_command`` can be wrapped): every call's wheel velocity, demanded force,
previous and new steer demand and steer target are recorded, and per wheel the weights of
the three headings the standstill blend mixes (the velocity heading ``w``, the force direction
``wf``, the held angle ``wh``, as ``wheel_command`` computes them from ``mc.standstill_speed_m_s``
and ``mc.hold_force_n``) are recomputed. Printed per wheel: the time with the hold dominant
(``wh > 0.5``), the steer-target steps above :data:`JUMP_RAD` in one control step, the flips of
the velocity heading and of the force heading by pi (the forward/backward choice nearer the
current angle) and the largest weight the flipped heading had when it flipped (0: the flip
cannot move the target). ``--window`` prints the per-wheel figures over a time window.

``--diverge`` (JIT on): the run at the defaults (plus ``--set``) and each
``benchmarks/urban_jerk.py`` perturbation (``PERTURB_KEYS`` +-1 %): the jerk p99 and the first
time the steer angles part by 1e-3, 1e-2 and 0.1 rad, with the base speed and the steer gap
(``D.STEER_MIS``) there, and the 0.5 s windows of the perturbed run with the most jerk steps.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from urban_jerk import parsed_set, perturbed_params, planar_jerk  # noqa: E402

from plant.layout import X  # noqa: E402
from wmds_service.control.layout import D  # noqa: E402
from wmds_service.runner import prepare_job, run_job  # noqa: E402

JUMP_RAD = 0.05  # a steer-target step [rad per control step] counted as a jump
JERK_COUNT_M_S3 = 5.0  # --diverge: jerk steps above this [m/s^3] are counted per window


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def trace(scenario: str, setup: str, params: dict[str, Any]) -> tuple[np.ndarray, Any, float]:
    """(calls, 8) rows vx, vy, fx, fy, previous demand, new demand, target, slip angle (wheels
    0, 1, 2 in turn each step), the control parameters and the control step [s]."""
    if os.environ.get("WMDS_NO_JIT") != "1":
        raise SystemExit("the trace wraps wheel_command: run with WMDS_NO_JIT=1")
    import wmds_service.control.motion_control as mc

    rows: list[tuple[float, ...]] = []
    original = mc.wheel_command

    def recorded(c, tp, vx, vy, fx, fy, fz, ws, ws_new):  # type: ignore[no-untyped-def]
        before = float(ws[0])
        out = original(c, tp, vx, vy, fx, fy, fz, ws, ws_new)
        rows.append((vx, vy, fx, fy, before, out[0], out[3], out[2]))
        return out

    mc.wheel_command = recorded
    try:
        result, _ = run_job(prepare_job(scenario, setup, params=params))
    finally:
        mc.wheel_command = original
    return np.array(rows), result.control_params, result.plant_params.solver.dt_s


def branch_figures(a: np.ndarray, control: Any, dt: float, window: tuple[float, float] | None,
                   every: int) -> None:
    v_stand = control.mc.standstill_speed_m_s
    f_hold = control.mc.hold_force_n
    for i in range(3):
        vx, vy, fx, fy, prev, _, target, _ = a[i::3].T
        t = np.arange(len(vx)) * dt
        speed = np.hypot(vx, vy)
        f_mag = np.hypot(fx, fy)
        w = _smoothstep(speed / v_stand)
        wf = (1.0 - w) * _smoothstep(f_mag / f_hold - 1.0)
        wh = 1.0 - w - wf
        th_flip = np.abs(_wrap(np.arctan2(vy, vx) - prev)) > 0.5 * np.pi
        rho_flip = np.abs(_wrap(np.arctan2(fy, fx) - prev)) > 0.5 * np.pi
        jumps = np.nonzero(np.abs(_wrap(np.diff(target))) > JUMP_RAD)[0] + 1
        kt = np.nonzero(np.diff(th_flip.astype(int)))[0] + 1
        kr = np.nonzero(np.diff(rho_flip.astype(int)))[0] + 1
        print(f"wheel {i}: hold dominant {100 * np.mean(wh > 0.5):.0f} % of the run, "
              f"|v| < {v_stand} m/s {100 * np.mean(speed < v_stand):.0f} %; target jumps "
              f"> {JUMP_RAD} rad/step: {len(jumps)}; velocity-heading flips {len(kt)} (largest "
              f"weight at a flip {w[kt].max() if len(kt) else 0.0:.3f}); force-heading flips "
              f"{len(kr)} (largest weight {wf[kr].max() if len(kr) else 0.0:.3f}); largest "
              f"target step {np.abs(_wrap(np.diff(target))).max():.4f} rad")
        for k in jumps[:10]:
            print(f"   jump t={t[k]:.3f} s {target[k - 1]:+.3f} -> {target[k]:+.3f} rad, "
                  f"|v| {speed[k]:.3f} m/s, |F| {f_mag[k]:.0f} N, w {w[k]:.2f} wf {wf[k]:.2f}")
    if window is None:
        return
    for k in range(int(window[0] / dt), int(window[1] / dt), every):
        line = f"t={k * dt:7.3f}"
        for i in range(3):
            vx, vy, fx, fy, _, dem, target, _ = a[3 * k + i]
            v_i = float(np.hypot(vx, vy))  # not `speed`: that name holds the run's array
            w_i = float(_smoothstep(np.array(v_i / v_stand)))
            wf_i = (1.0 - w_i) * float(_smoothstep(np.array(np.hypot(fx, fy) / f_hold - 1.0)))
            line += (f" | {i}: v {v_i:.3f} th {np.arctan2(vy, vx):+.2f} rho "
                     f"{np.arctan2(fy, fx):+.2f} F {np.hypot(fx, fy):4.0f} w {w_i:.2f} "
                     f"wf {wf_i:.2f} tgt {target:+.3f} dem {dem:+.3f}")
        print(line)


def diverge(scenario: str, setup: str, params: dict[str, Any]) -> None:
    runs = []
    for p in perturbed_params(params):
        res, met = run_job(prepare_job(scenario, setup, params=p))
        ax, ay, _ = res.perceived()
        j = planar_jerk(ax, ay, res.plant_params.solver.dt_s)
        runs.append((p, res, j, met["perception"]["score"]))
    r0 = runs[0][1]
    t = np.asarray(r0.t_s[:r0.n_steps])
    s0 = np.asarray(r0.states[:-1], dtype=float)
    d0 = np.asarray(r0.diagnostics, dtype=float)
    print(f"defaults: jerk p99 {np.percentile(runs[0][2], 99):.2f} m/s^3, "
          f"score {runs[0][3]:.2f}")
    for p, res, j, score in runs[1:]:
        moved = {k: v for k, v in p.items() if params.get(k) != v}
        s = np.asarray(res.states[:-1], dtype=float)
        gap = np.max(np.abs(s[:, X.DELTA:X.DELTA + 3] - s0[:, X.DELTA:X.DELTA + 3]), axis=1)
        parts = []
        for thr in (1e-3, 1e-2, 1e-1):
            if not np.any(gap > thr):
                parts.append(f">{thr:g} never")
                continue
            k = int(np.argmax(gap > thr))
            v = float(np.hypot(s0[k, X.VEL_X], s0[k, X.VEL_Y]))
            parts.append(f">{thr:g} rad at {t[k]:.2f} s (|v| {v:.2f} m/s, gap "
                         f"{d0[k, D.STEER_MIS]:.2f} rad)")
        print(f"{moved}: p99 {np.percentile(j, 99):.2f}, score {score:.2f}; steer angles part "
              + "; ".join(parts))
        n_win = int(round(0.5 / res.plant_params.solver.dt_s))
        counts = [(int(np.sum(j[b:b + n_win] > JERK_COUNT_M_S3)), b)
                  for b in range(0, len(j), n_win)]
        for c, b in sorted(counts, reverse=True)[:3]:
            k = b + int(np.argmax(j[b:b + n_win]))
            dd = np.asarray(res.diagnostics[k], dtype=float)
            print(f"   {t[b]:5.1f}-{t[b] + 0.5:5.1f} s: {c} steps > {JERK_COUNT_M_S3:g} m/s^3, "
                  f"max {j[k]:.1f} at {t[k]:.3f} s, |v| {np.hypot(dd[D.VX_EST], dd[D.VY_EST]):.2f}"
                  f" m/s, steer gap {dd[D.STEER_MIS]:.2f} rad")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--setup", default="dynCLC")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--window", default="", help="T0,T1 [s]: per-wheel figures over it")
    ap.add_argument("--every", type=int, default=50, help="--window: every n-th step")
    ap.add_argument("--diverge", action="store_true",
                    help="the perturbed runs against the defaults")
    a = ap.parse_args(argv)
    params = parsed_set(ap, a.set)
    if a.diverge:
        diverge(a.scenario, a.setup, params)
        return 0
    window = None
    if a.window:
        lo, sep, hi = a.window.partition(",")
        if not sep:
            ap.error(f"--window expects T0,T1, got {a.window!r}")
        window = (float(lo), float(hi))
    rows, control, dt = trace(a.scenario, a.setup, params)
    branch_figures(rows, control, dt, window, a.every)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
