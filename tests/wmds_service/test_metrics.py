"""The run metrics (wmds_service/metrics.py) against independent references: shifts built into
broadband signals, closed-form statistics of constructed errors, scipy's convex hull, and the
path of short runs whose geometry is known (a straight line, one lap of a circle)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from plant.layout import X, Y
from wmds_service.control.layout import D
from wmds_service.control.params import SETUPS
from wmds_service.metrics import compute_metrics, error_stats, hull_area_m2, latency_ms, workspace
from wmds_service.reference import ReferenceMotion
from wmds_service.runner import job_reference, prepare_job
from wmds_service.scenarios.paper import build_reference
from wmds_service.simulation import SimulationResult, simulate

G = 9.80665  # m/s^2, standard gravity (CGPM 1901)
ERROR_KEYS = {"unit", "mean", "rms", "p50_abs", "p95_abs", "p99_abs", "max_abs",
              "drift_per_min", "latency_ms"}


# --------------------------------------------------------------------------- latency
def _shifted(n: int, shift: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """White noise ``ref`` and ``sim[k] = ref[k - shift]`` cut from one longer record (no
    wrap-around): sim lags ref by ``shift`` samples (leads when negative)."""
    pad = abs(shift) + 1
    base = np.random.default_rng(seed).standard_normal(n + 2 * pad)
    ref = base[pad:pad + n]
    sim = base[pad - shift:pad - shift + n]
    return ref, sim


@pytest.mark.parametrize("shift", [-499, -120, -1, 0, 1, 7, 333, 500])
def test_latency_recovers_a_known_shift(shift: int) -> None:
    dt = 0.001
    ref, sim = _shifted(3000, shift, seed=1000 + shift)
    assert latency_ms(ref, sim, dt) == pytest.approx(shift * dt * 1000.0, abs=1e-9)


@pytest.mark.parametrize(("dt", "shift"), [(0.002, 41), (0.01, -13), (0.0005, 250)])
def test_latency_scales_with_the_step(dt: float, shift: int) -> None:
    ref, sim = _shifted(4000, shift, seed=7)
    assert latency_ms(ref, sim, dt) == pytest.approx(shift * dt * 1000.0, abs=1e-9)


def test_latency_of_a_short_record_and_a_scaled_copy() -> None:
    # 120 samples: the search window is the record (n - 1), not 0.5 s; an offset and a gain
    # do not move the correlation peak
    ref, sim = _shifted(120, -31, seed=3)
    assert latency_ms(ref, 3.0 * sim + 5.0, 0.001) == pytest.approx(-31.0, abs=1e-9)


def test_latency_matches_a_direct_cross_correlation() -> None:
    """Two correlated random signals without an exact shift: the lag of the largest direct
    sum a[k] b[k + L] over |L| <= 0.5 s."""
    rng = np.random.default_rng(21)
    n, dt = 2000, 0.001
    x = rng.standard_normal(n + 100)
    ref = x[50:50 + n]
    sim = 0.6 * x[50 - 17:50 - 17 + n] + 0.5 * x[50 + 4:50 + 4 + n] + rng.standard_normal(n)
    a = ref - ref.mean()
    b = sim - sim.mean()
    m = int(0.5 / dt)
    lags = np.arange(-m, m + 1)
    corr = [np.dot(a[:n - lag], b[lag:]) if lag >= 0 else np.dot(a[-lag:], b[:n + lag])
            for lag in lags]
    expected = int(lags[int(np.argmax(corr))])
    assert expected == 17
    assert latency_ms(ref, sim, dt) == pytest.approx(expected * dt * 1000.0, abs=1e-9)


def test_latency_outside_the_window_is_not_reported() -> None:
    ref, sim = _shifted(5000, 800, seed=5)  # 0.8 s: beyond the 0.5 s search window
    assert abs(latency_ms(ref, sim, 0.001)) <= 500.0


def test_latency_of_a_constant_is_zero() -> None:
    sig = np.random.default_rng(1).standard_normal(1000)
    const = np.full(1000, 3.7)
    assert latency_ms(const, sig, 0.001) == 0.0
    assert latency_ms(sig, const, 0.001) == 0.0
    assert latency_ms(const, const, 0.001) == 0.0


# --------------------------------------------------------------------------- error statistics
def _f64(a: object) -> NDArray[np.float64]:
    return np.asarray(a, dtype=np.float64)


def test_error_stats_of_a_sine() -> None:
    """e = A sin(2 pi f t) over whole periods: mean 0, rms A/sqrt(2), max A; |sin| of a
    uniform phase has the quantile function sin(q pi/2)."""
    amp, f, dt = 1.7, 2.0, 0.0005
    t = _f64(np.arange(int(round(5.0 / dt))) * dt)  # 10 periods, 1000 samples each
    ref = _f64(amp * np.sin(2.0 * math.pi * f * t))
    s = error_stats(ref, np.zeros_like(ref), t, "m/s^2")
    assert set(s) == ERROR_KEYS
    assert s["unit"] == "m/s^2"
    assert s["mean"] == pytest.approx(0.0, abs=1e-12)
    assert s["rms"] == pytest.approx(amp / math.sqrt(2.0), rel=1e-12)
    assert s["max_abs"] == pytest.approx(amp, rel=1e-12)
    for key, q in (("p50_abs", 0.50), ("p95_abs", 0.95), ("p99_abs", 0.99)):
        assert s[key] == pytest.approx(amp * math.sin(q * math.pi / 2.0), abs=amp * 2e-3), key
    assert s["latency_ms"] == 0.0  # sim is constant


def test_error_stats_sign_and_drift() -> None:
    """e = ref - sim = c + slope t exactly (sim is noise, ref = sim + line): drift_per_min is
    the slope in units per minute, the mean the line's mean, and the sign is ref - sim."""
    dt = 0.001
    t = _f64(np.arange(20_000) * dt)  # 20 s
    sim = _f64(np.random.default_rng(2).standard_normal(size=t.shape[0]))
    c, slope = -0.3, 0.025  # m/s^2, m/s^2 per s
    line = _f64(c + slope * t)
    s = error_stats(sim + line, sim, t, "m/s^2")
    assert s["drift_per_min"] == pytest.approx(slope * 60.0, rel=1e-9)
    assert s["mean"] == pytest.approx(c + slope * t.mean(), rel=1e-9)
    assert s["rms"] == pytest.approx(math.sqrt(np.mean(line**2)), rel=1e-9)
    assert s["max_abs"] == pytest.approx(max(abs(c), abs(c + slope * t[-1])), rel=1e-9)
    flipped = error_stats(sim, sim + line, t, "m/s^2")
    assert flipped["drift_per_min"] == pytest.approx(-slope * 60.0, rel=1e-9)
    assert flipped["mean"] == pytest.approx(-s["mean"], rel=1e-12)


def test_error_stats_percentiles_of_known_values() -> None:
    """|e| takes every integer 0..100 once (random signs and order): the p-th percentile is
    p, the rms sqrt(sum k^2 / 101) = sqrt(3350)."""
    rng = np.random.default_rng(4)
    mag = rng.permutation(101).astype(np.float64)
    e = _f64(mag * rng.choice([-1.0, 1.0], size=101))
    t = _f64(np.arange(101) * 0.01)
    s = error_stats(e + 2.0, np.full(101, 2.0), t, "rad/s^2")
    assert s["unit"] == "rad/s^2"
    assert (s["p50_abs"], s["p95_abs"], s["p99_abs"], s["max_abs"]) == pytest.approx(
        (50.0, 95.0, 99.0, 100.0), abs=1e-12)
    assert s["rms"] == pytest.approx(math.sqrt(3350.0), rel=1e-12)
    assert s["mean"] == pytest.approx(float(np.sum(e)) / 101.0, abs=1e-12)


def test_error_stats_latency_uses_the_time_grid() -> None:
    ref, sim = _shifted(3000, 9, seed=8)
    t = _f64(np.arange(3000) * 0.002)
    assert error_stats(ref, sim, t, "m/s^2")["latency_ms"] == pytest.approx(18.0, abs=1e-9)


def test_error_stats_of_two_samples_has_no_drift() -> None:
    s = error_stats(np.array([1.0, 3.0]), np.array([0.0, 0.0]), np.array([0.0, 0.001]), "m")
    assert s["drift_per_min"] == 0.0
    assert s["mean"] == 2.0 and s["max_abs"] == 3.0


# --------------------------------------------------------------------------- convex hull
@pytest.mark.parametrize("n", [3, 4, 10, 257, 5000])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hull_area_matches_scipy_on_random_clouds(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 2)) * [40.0, 3.0] + [1.0e3, -250.0]  # anisotropic, off origin
    expected = ConvexHull(pts).volume  # qhull: a 2-D hull's "volume" is its area
    assert hull_area_m2(pts) == pytest.approx(expected, rel=1e-9)
    assert hull_area_m2(pts[rng.permutation(n)]) == pytest.approx(expected, rel=1e-9)


def test_hull_area_of_uniform_points_in_a_disc_matches_scipy() -> None:
    rng = np.random.default_rng(9)
    r = 25.0 * np.sqrt(rng.random(20_000))
    phi = rng.random(20_000) * 2.0 * math.pi
    pts = np.column_stack((r * np.cos(phi), r * np.sin(phi)))
    area = hull_area_m2(pts)
    assert area == pytest.approx(ConvexHull(pts).volume, rel=1e-12)
    assert area == pytest.approx(math.pi * 25.0**2, rel=5e-3)


def test_hull_area_of_a_regular_polygon() -> None:
    """Every point on the hull: the area of a regular n-gon, n r^2 sin(2 pi/n) / 2."""
    for n, r in ((3, 1.0), (5, 2.0), (64, 10.0), (1000, 25.0)):
        phi = 2.0 * math.pi * np.arange(n) / n + 0.3
        pts = np.column_stack((r * np.cos(phi), r * np.sin(phi)))
        assert hull_area_m2(pts) == pytest.approx(0.5 * n * r * r * math.sin(2 * math.pi / n),
                                                  rel=1e-12)


def test_hull_area_of_a_square_with_edge_and_duplicate_points() -> None:
    corners = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]])
    grid = np.stack(np.meshgrid(np.arange(4.0), np.arange(4.0)), axis=-1).reshape(-1, 2)
    pts = np.vstack([corners] * 5 + [grid] * 3)  # corners repeated, edge and inner points
    pts = pts[np.random.default_rng(6).permutation(pts.shape[0])]
    assert hull_area_m2(pts) == 9.0
    rotated = pts @ np.array([[math.cos(0.4), -math.sin(0.4)], [math.sin(0.4), math.cos(0.4)]])
    assert hull_area_m2(rotated) == pytest.approx(9.0, rel=1e-12)


def test_hull_area_of_degenerate_sets_is_zero() -> None:
    rng = np.random.default_rng(12)
    s = rng.random(200) * 50.0
    line = np.column_stack((3.0 + 0.6 * s, -1.0 + 0.8 * s))  # collinear, random order
    assert hull_area_m2(line) == pytest.approx(0.0, abs=1e-9)
    assert hull_area_m2(np.column_stack((s, np.zeros_like(s)))) == 0.0  # on the x axis
    assert hull_area_m2(np.column_stack((np.zeros_like(s), s))) == 0.0  # on the y axis
    assert hull_area_m2(np.tile([[2.0, 5.0]], (50, 1))) == 0.0  # one point, 50 times
    assert hull_area_m2(np.array([[0.0, 0.0], [1.0, 1.0]])) == 0.0  # fewer than 3
    assert hull_area_m2(np.zeros((0, 2))) == 0.0
    # a triangle whose vertices are each repeated
    tri = np.repeat(np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 2.0]]), 7, axis=0)
    assert hull_area_m2(tri) == 4.0


# --------------------------------------------------------------------------- runs with a known path
def _constant_curvature(v_m_s: float, kappa_1_m: float, duration_s: float) -> ReferenceMotion:
    return build_reference(
        name="arc", description="constant speed and curvature", dt_s=0.001,
        duration_s=duration_s, v0_m_s=v_m_s, accel_knots=[],
        curvature=lambda s: (np.full_like(s, kappa_1_m), np.zeros_like(s)))


CIRCLE_R_M = 25.0
CIRCLE_V_M_S = 10.0  # ay 4 m/s^2
CIRCLE_S = 2.0 * math.pi * CIRCLE_R_M / CIRCLE_V_M_S + 0.5  # one lap and a bit


@pytest.fixture(scope="module")
def straight() -> SimulationResult:
    job = prepare_job("horizontal8", "dynCLC")  # paper defaults: tilt and washout off
    return simulate(_constant_curvature(10.0, 0.0, 2.0), SETUPS["dynCLC"], job.plant,
                    job.control)


@pytest.fixture(scope="module")
def circle() -> SimulationResult:
    job = prepare_job("horizontal8", "dynCLC")  # tilt and washout off: full scale
    return simulate(_constant_curvature(CIRCLE_V_M_S, 1.0 / CIRCLE_R_M, CIRCLE_S),
                    SETUPS["dynCLC"], job.plant, job.control)


@pytest.fixture(scope="module")
def tilted() -> SimulationResult:
    """2 s of the paper's horizontal-8 with tilt coordination on (washout off)."""
    job = prepare_job("horizontal8", "dynCLC", duration_s=2.0, params={"tilt.enabled": 1})
    return simulate(job_reference(job), SETUPS["dynCLC"], job.plant, job.control)


def _path(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    px = np.array(result.states[:, X.POS_X], dtype=np.float64)
    py = np.array(result.states[:, X.POS_Y], dtype=np.float64)
    return px - px[0], py - py[0]


def test_workspace_of_a_straight_line(straight: SimulationResult) -> None:
    w = workspace(straight)
    px, py = _path(straight)
    print(f"straight 2 s at 10 m/s: {w}")
    assert "limit_m" not in w and "exceeds_limit" not in w
    # the base drives the reference at full scale: 20 m along x
    assert w["max_distance_m"] == pytest.approx(20.0, rel=1e-3)
    assert w["path_length_m"] == pytest.approx(20.0, rel=1e-3)
    assert w["bbox_m"][0] == pytest.approx(20.0, rel=1e-3)
    assert 0.0 <= w["bbox_m"][1] < 0.1
    assert w["hull_area_m2"] < 20.0 * 0.1
    assert w["max_tilt_rad"] == 0.0  # tilt coordination off
    # independent numpy on the recorded states
    assert w["max_distance_m"] == pytest.approx(float(np.hypot(px, py).max()), rel=1e-12)
    assert w["bbox_m"] == pytest.approx([np.ptp(px), np.ptp(py)], rel=1e-12)
    assert w["hull_area_m2"] == pytest.approx(ConvexHull(np.column_stack((px, py))).volume,
                                              rel=1e-9)


def test_workspace_of_one_lap_of_a_circle(circle: SimulationResult) -> None:
    w = workspace(circle, limit_m=30.0)
    px, py = _path(circle)
    n = circle.n_steps
    print(f"circle r = 25 m at 10 m/s, {n} steps: {w}")
    r = CIRCLE_R_M
    assert w["max_distance_m"] == pytest.approx(2.0 * r, rel=0.01)  # the diameter
    assert w["bbox_m"] == pytest.approx([2.0 * r, 2.0 * r], rel=0.015)
    assert w["hull_area_m2"] == pytest.approx(math.pi * r * r, rel=0.02)
    assert w["path_length_m"] == pytest.approx(CIRCLE_V_M_S * n * 1e-3, rel=2e-3)
    assert w["limit_m"] == 30.0 and w["exceeds_limit"] is True
    # independent numpy / scipy on the recorded states and diagnostics
    assert w["max_distance_m"] == pytest.approx(float(np.hypot(px, py).max()), rel=1e-12)
    assert w["bbox_m"] == pytest.approx([np.ptp(px), np.ptp(py)], rel=1e-12)
    assert w["path_length_m"] == pytest.approx(
        float(np.sum(np.hypot(np.diff(px), np.diff(py)))), rel=1e-12)
    assert w["hull_area_m2"] == pytest.approx(ConvexHull(np.column_stack((px, py))).volume,
                                              rel=1e-9)
    assert w["max_tilt_rad"] == 0.0  # tilt coordination off


def test_workspace_max_tilt(tilted: SimulationResult) -> None:
    d = tilted.diagnostics.astype(np.float64)
    tilt = np.hypot(d[:, D.TILT_X], d[:, D.TILT_Y])
    w = workspace(tilted)
    print(f"horizontal-8, 2 s, tilt on: max tilt {w['max_tilt_rad']:.4f} rad")
    assert w["max_tilt_rad"] == pytest.approx(float(tilt.max()), rel=1e-12)
    assert w["max_tilt_rad"] > 0.01, "tilt coordination should tilt the cabin in the turn"


def test_workspace_limit_flag(circle: SimulationResult) -> None:
    d = workspace(circle)["max_distance_m"]
    assert workspace(circle, limit_m=d + 0.01)["exceeds_limit"] is False
    assert workspace(circle, limit_m=d - 0.01)["exceeds_limit"] is True


# --------------------------------------------------------------------------- the metrics document
def test_compute_metrics_document(tilted: SimulationResult) -> None:
    overrides = {"tilt.enabled": 1}
    m = compute_metrics(tilted, overrides=overrides, limit_m=60.0)
    overrides["tilt.enabled"] = 0
    assert set(m) == {"scenario", "source", "setup", "duration_s", "dt_s", "overrides",
                      "params_hash", "finite", "errors", "reference", "simulated",
                      "perception", "workspace", "actuators", "tracking"}
    assert m["overrides"] == {"tilt.enabled": 1}, "the document keeps its own copy"
    assert (m["scenario"], m["source"], m["setup"]) == ("horizontal8", "paper", "dynCLC")
    assert m["dt_s"] == 0.001
    assert m["duration_s"] == pytest.approx(tilted.n_steps * 0.001, rel=1e-12)
    assert m["params_hash"] == tilted.params_hash
    assert m["finite"] is True
    assert m["workspace"]["exceeds_limit"] is False
    json.dumps(m, allow_nan=False)  # a finite run's document is plain JSON
    # error RMS and mean against numpy on the result's own arrays (perceived = platform
    # acceleration + g sin(tilt), paper eq. 9-11)
    n = tilted.n_steps
    ref = tilted.reference
    y = tilted.outputs.astype(np.float64)
    d = tilted.diagnostics.astype(np.float64)
    sims = {"ax": y[:, Y.AX_TRUE] + G * np.sin(d[:, D.TILT_X]),
            "ay": y[:, Y.AY_TRUE] + G * np.sin(d[:, D.TILT_Y]),
            "yaw_acc": y[:, Y.YAW_ACC_TRUE]}
    refs = {"ax": ref.ax_m_s2[:n], "ay": ref.ay_m_s2[:n], "yaw_acc": ref.yaw_acc_rad_s2[:n]}
    units = {"ax": "m/s^2", "ay": "m/s^2", "yaw_acc": "rad/s^2"}
    for axis in ("ax", "ay", "yaw_acc"):
        e = refs[axis] - sims[axis]
        got = m["errors"][axis]
        assert set(got) == ERROR_KEYS and got["unit"] == units[axis]
        assert got["rms"] == pytest.approx(float(np.sqrt(np.mean(e**2))), rel=1e-9), axis
        assert got["mean"] == pytest.approx(float(np.mean(e)), rel=1e-9, abs=1e-12), axis
        assert got["max_abs"] == pytest.approx(float(np.abs(e).max()), rel=1e-9), axis
    print(f"horizontal-8 2 s, tilt on, ay error: {m['errors']['ay']}")
    assert np.abs(d[:, D.TILT_Y]).max() > 0.01, "the tilt term is exercised"


def test_compute_metrics_flags_a_non_finite_run(straight: SimulationResult) -> None:
    states = np.array(straight.states)
    states[50, X.VEL_X] = np.nan
    broken = dataclasses.replace(straight, states=states)
    assert compute_metrics(broken, overrides={})["finite"] is False
    outputs = np.array(straight.outputs)
    outputs[10, Y.FZ] = np.inf
    assert compute_metrics(dataclasses.replace(straight, outputs=outputs),
                           overrides={})["finite"] is False
