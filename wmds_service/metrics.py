"""Metrics of a run (schema in the README): acceleration error per axis (paper eq. 9-11),
reference quality, what the driver gets (jerk), vestibular perception (``perception.py``),
workspace use and actuator demand. Computed vectorised after the run."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.layout import X, Y
from wmds_service.control.layout import D
from wmds_service.perception import PerceptionParams, perception_metrics
from wmds_service.scenarios.path_reference import planar_jerk, reference_quality
from wmds_service.simulation import SimulationResult, column

FloatArray = NDArray[np.float64]
MAX_LAG_S = 0.5  # search window of the cross-correlation latency


def latency_ms(ref: FloatArray, sim: FloatArray, dt_s: float) -> float:
    """Lag [ms] of ``sim`` behind ``ref`` maximising their cross-correlation (positive: sim
    lags), searched within +-0.5 s; 0 when either signal is constant."""
    a = ref - ref.mean()
    b = sim - sim.mean()
    if np.allclose(a, 0.0) or np.allclose(b, 0.0):
        return 0.0
    n = a.shape[0]
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    xc = np.fft.irfft(np.fft.rfft(b, nfft) * np.conj(np.fft.rfft(a, nfft)), nfft)
    max_lag = min(n - 1, int(MAX_LAG_S / dt_s))
    lags = np.concatenate((np.arange(0, max_lag + 1), np.arange(-max_lag, 0)))
    vals = np.concatenate((xc[: max_lag + 1], xc[nfft - max_lag:]))
    return float(lags[int(np.argmax(vals))] * dt_s * 1000.0)


def error_stats(ref: FloatArray, sim: FloatArray, t: FloatArray, unit: str) -> dict[str, Any]:
    """Statistics of e = ref - sim. ``drift_per_min``: slope of the least-squares line
    through e(t), in unit per minute (a persistent trend, not noise)."""
    e = ref - sim
    ae = np.abs(e)
    dt = float(t[1] - t[0])
    slope = float(np.polyfit(t, e, 1)[0]) if t.shape[0] > 2 else 0.0
    return {
        "unit": unit,
        "mean": float(e.mean()),
        "rms": float(np.sqrt(np.mean(e * e))),
        "p50_abs": float(np.percentile(ae, 50)),
        "p95_abs": float(np.percentile(ae, 95)),
        "p99_abs": float(np.percentile(ae, 99)),
        "max_abs": float(ae.max()),
        "drift_per_min": slope * 60.0,
        "latency_ms": latency_ms(ref, sim, dt),
    }


def hull_area_m2(points: FloatArray) -> float:
    """Area of the convex hull of 2-D points (Andrew's monotone chain, shoelace formula).

    Written out rather than taken from ``scipy.spatial`` so that a run's process does not pay
    scipy's ~30 MB import for one hull (the 60 s run's memory budget); tested against scipy.
    The chain runs compiled (:func:`_hull_area_sorted`) over the points sorted by x, then y.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[0] < 3:
        return 0.0
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    x = np.ascontiguousarray(pts[order, 0])
    y = np.ascontiguousarray(pts[order, 1])
    return float(_hull_area_sorted(x, y, np.empty(2 * x.shape[0] + 1, dtype=np.int64)))


@kernel
def _hull_area_sorted(x: FloatArray, y: FloatArray, chain: NDArray[np.int64]) -> float:
    """Monotone chain over points sorted by (x, y) (duplicates allowed: they are dropped as
    collinear); ``chain`` is scratch for 2 n + 1 indices. Returns the hull's area."""
    n = x.shape[0]
    k = 0
    for half in range(2):  # lower hull left to right, then upper hull right to left
        keep = 2 if half == 0 else k + 1  # the upper hull never pops into the lower one
        for j in range(n):
            i = j if half == 0 else n - 1 - j
            if half == 1 and j == 0:
                continue  # the last point already closes the lower hull
            while k >= keep:
                a = chain[k - 2]
                b = chain[k - 1]
                if (x[b] - x[a]) * (y[i] - y[a]) - (y[b] - y[a]) * (x[i] - x[a]) > 0.0:
                    break
                k -= 1
            chain[k] = i
            k += 1
    m = k - 1  # the chain ends where it started
    if m < 3:
        return 0.0
    area = 0.0
    for j in range(m):
        a = chain[j]
        b = chain[j + 1]
        area += x[a] * y[b] - x[b] * y[a]
    return 0.5 * abs(area)


def simulated_motion(result: SimulationResult) -> dict[str, float]:
    """What the driver gets (``SimulationResult.perceived()``): the 2-D jerk magnitude
    ``|d(ax, ay)/dt|`` by the definition of ``reference.jerk_p99_abs`` (central differences,
    99th percentile), and its peak."""
    ax, ay, _ = result.perceived()
    jerk = planar_jerk(ax, ay, result.plant_params.solver.dt_s)
    return {"jerk_p99_abs": float(np.percentile(jerk, 99.0)),
            "jerk_max_abs": float(jerk.max())}


def workspace(result: SimulationResult, limit_m: float | None = None) -> dict[str, Any]:
    """Hall floor the run needs: extent, distance from the start, hull area, path, tilt."""
    px = column(result.states, X.POS_X)
    py = column(result.states, X.POS_Y)
    px -= px[0]
    py -= py[0]
    dist = np.hypot(px, py)
    area = hull_area_m2(np.column_stack((px, py))) if dist.max() > 1e-6 else 0.0
    tilt = np.hypot(result.diagnostics[:, D.TILT_X], result.diagnostics[:, D.TILT_Y])
    out: dict[str, Any] = {
        "max_distance_m": float(dist.max()),
        "bbox_m": [float(px.max() - px.min()), float(py.max() - py.min())],
        "hull_area_m2": area,
        "path_length_m": float(np.sum(np.hypot(np.diff(px), np.diff(py)))),
        "max_tilt_rad": float(tilt.max()),
    }
    if limit_m is not None:
        out["limit_m"] = limit_m
        out["exceeds_limit"] = bool(dist.max() > limit_m)
    return out


def tracking(result: SimulationResult) -> dict[str, float]:
    """Distance between the WMDS CG and the reference vehicle, both from the start. With
    washout off the WMDS drives the maneuver at full scale, so this measures drift."""
    n = result.n_steps
    ref = result.reference
    px = column(result.states, X.POS_X)
    py = column(result.states, X.POS_Y)
    px = px[1:] - px[0]
    py = py[1:] - py[0]
    dev = np.hypot(px - (ref.x_m[1:n + 1] - ref.x_m[0]), py - (ref.y_m[1:n + 1] - ref.y_m[0]))
    return {"path_deviation_max_m": float(dev.max()), "path_deviation_end_m": float(dev[-1])}


def actuators(result: SimulationResult) -> dict[str, float]:
    """Friction utilisation |F|/Fz of the tires, torque, steer rate, electrical power/energy."""
    y = result.outputs
    fz = y[:, Y.FZ:Y.FZ + 3]
    f = np.hypot(y[:, Y.FX:Y.FX + 3], y[:, Y.FY:Y.FY + 3])
    util = np.where(fz > 1.0, f / np.maximum(fz, 1.0), 0.0).max(axis=1)
    power = y[:, Y.DRIVE_POWER:Y.DRIVE_POWER + 3].sum(axis=1, dtype=np.float64) + y[
        :, Y.STEER_POWER:Y.STEER_POWER + 3].sum(axis=1, dtype=np.float64)
    dt = result.plant_params.solver.dt_s
    steer_rate = result.states[1:, X.DELTA_RATE:X.DELTA_RATE + 3]
    return {
        "friction_utilization_max": float(util.max()),
        "friction_utilization_p95": float(np.percentile(util, 95)),
        "drive_torque_peak_nm": float(np.abs(y[:, Y.HUB_TORQUE:Y.HUB_TORQUE + 3]).max()),
        "steer_rate_peak_rad_s": float(np.abs(steer_rate).max()),
        "power_peak_w": float(power.max()),
        "energy_j": float(np.sum(np.maximum(power, 0.0)) * dt),
        "energy_net_j": float(np.sum(power) * dt),
    }


def compute_metrics(
    result: SimulationResult, *, overrides: dict[str, Any], limit_m: float | None = None,
    perception: PerceptionParams | None = None,
) -> dict[str, Any]:
    """The metrics.json document of a run (``perception``: the perception model parameters,
    default ``wmds_service/data/perception_default.toml``)."""
    ref = result.reference
    n = result.n_steps
    t = result.t_s
    ax, ay, yz = result.perceived()
    finite = bool(np.isfinite(result.states).all() and np.isfinite(result.outputs).all())
    out: dict[str, Any] = {
        "scenario": ref.name,
        "source": ref.source,
        "setup": result.setup.name,
        "duration_s": float(n * result.plant_params.solver.dt_s),
        "dt_s": result.plant_params.solver.dt_s,
        "overrides": dict(overrides),
        "params_hash": result.params_hash,
        "finite": finite,
        "errors": {
            "ax": error_stats(ref.ax_m_s2[:n], ax, t, "m/s^2"),
            "ay": error_stats(ref.ay_m_s2[:n], ay, t, "m/s^2"),
            "yaw_acc": error_stats(ref.yaw_acc_rad_s2[:n], yz, t, "rad/s^2"),
        },
        "reference": reference_quality(ref),
        "simulated": simulated_motion(result),
        "perception": perception_metrics(result, perception),
        "workspace": workspace(result, limit_m),
        "actuators": actuators(result),
        "tracking": tracking(result),
    }
    if result.cueing is not None:
        # the model-predictive MCA's solves, fall backs and solve times (mca.mode = mpc)
        out["mca"] = dict(result.cueing)
    return out
