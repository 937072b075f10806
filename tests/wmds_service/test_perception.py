"""Vestibular perception models, their discretisation and the perception metrics.

References are independent of the code under test: closed-form step responses by partial
fractions, ``scipy.signal`` (tf2ss, cont2discrete, dlsim) and ``scipy.linalg.expm``, and
constructed signals whose metrics are known by hand.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from plant import _jit
from plant.params import ParameterError
from wmds_service import perception as pc

DT = 1e-3
P = pc.load_perception_params()


# -- parameters ---------------------------------------------------------------------------

def test_default_file_holds_the_cited_values() -> None:
    o, c, th = P.otolith, P.canal, P.threshold
    assert (o.gain, o.tau_a_s, o.tau_l_s, o.tau_s_s) == (1.0, 13.2, 5.33, 0.66)
    assert (c.tau_l_roll_s, c.tau_l_pitch_s, c.tau_l_yaw_s, c.tau_s_s, c.tau_a_s) == (
        6.1, 5.3, 10.2, 0.1, 30.0)
    assert (th.fx_m_s2, th.fy_m_s2) == (0.063, 0.057)
    for value, deg_s in ((th.roll_rate_rad_s, 2.04), (th.pitch_rate_rad_s, 2.07),
                         (th.yaw_rate_rad_s, 1.5)):
        assert value == pytest.approx(math.radians(deg_s), rel=1e-9)
    assert pc.PerceptionParams() == P  # dataclass defaults and the file agree


def test_loader_rejects_unknown_keys_and_bad_values(tmp_path: Path) -> None:
    bad = tmp_path / "p.toml"
    bad.write_text("[otolith]\ntau_x_s = 1.0\n")
    with pytest.raises(ParameterError, match=r"otolith\.tau_x_s.*p\.toml.*otolith\.tau_a_s"):
        pc.load_perception_params(bad)
    bad.write_text("[vision]\ngain = 1.0\n")
    with pytest.raises(ParameterError, match=r"vision.*unknown section.*otolith"):
        pc.load_perception_params(bad)
    with pytest.raises(ParameterError, match=r"canal\.tau_s_s.*must be > 0"):
        pc.load_perception_params(overrides={"canal.tau_s_s": 0.0})
    with pytest.raises(ParameterError, match="unknown parameter"):
        pc.load_perception_params(overrides={"canal.tau_l_heave_s": 1.0})
    assert pc.load_perception_params(overrides={"canal.tau_l_yaw_s": 7.0}).canal.tau_l_yaw_s \
        == 7.0
    with pytest.raises(ValueError, match="valid: fx, fy, roll_rate"):
        pc.channel_tf(P, "heave")


# -- models and discretisation --------------------------------------------------------------

def _otolith_step(t: np.ndarray, k: float, ta: float, tl: float, ts: float) -> np.ndarray:
    """Step response of K (ta s + 1)/((tl s + 1)(ts s + 1)) by partial fractions of H(s)/s:
    residues K at 0, -K (tl - ta)/(tl - ts) at -1/tl, -K (ts - ta)/(ts - tl) at -1/ts."""
    return k * (1.0 - (tl - ta) / (tl - ts) * np.exp(-t / tl)
                - (ts - ta) / (ts - tl) * np.exp(-t / ts))


def _canal_step(t: np.ndarray, w0: float, tl: float, ts: float, ta: float) -> np.ndarray:
    """Response to a velocity step w0 of tl ta s^2/((tl s+1)(ts s+1)(ta s+1)):
    Y(s) = w0 s / (ts (s + a)(s + b)(s + c)), a, b, c = 1/tl, 1/ts, 1/ta; residue at -p is
    -p / (ts prod_{q != p} (q - p))."""
    poles = (1.0 / tl, 1.0 / ts, 1.0 / ta)
    y = np.zeros_like(t)
    for p in poles:
        others = [q for q in poles if q != p]
        y += -p / (ts * (others[0] - p) * (others[1] - p)) * np.exp(-p * t)
    return w0 * y


def test_otolith_dc_gain_and_step_response_match_the_closed_form() -> None:
    o = P.otolith
    model = pc.discretize_zoh(pc.otolith_tf(o), DT)
    assert model.dc_gain == pytest.approx(o.gain, rel=1e-11)
    n = 40000  # 40 s, past several tau_l
    y = pc.simulate_model(model, np.ones(n))
    t = np.arange(n) * DT
    # ZOH is exact for a step: the samples are the continuous response at t_k
    ref = _otolith_step(t, o.gain, o.tau_a_s, o.tau_l_s, o.tau_s_s)
    np.testing.assert_allclose(y, ref, rtol=0.0, atol=1e-12)
    assert y[0] == 0.0
    assert y.max() == pytest.approx(ref.max(), rel=1e-12)
    assert y.max() > 1.5 * o.gain  # the lead overshoots a sustained step, then settles at K
    assert y[-1] == pytest.approx(o.gain, rel=2e-3)
    # another gain scales the response
    g2 = pc.discretize_zoh(pc.otolith_tf(pc.Otolith(gain=0.4)), DT)
    np.testing.assert_allclose(pc.simulate_model(g2, np.ones(n)), 0.4 * y, rtol=1e-12,
                               atol=1e-15)


@pytest.mark.parametrize("axis", ["roll", "pitch", "yaw"])
def test_canal_velocity_step_decays_with_tau_l(axis: str) -> None:
    c = P.canal
    tl = getattr(c, f"tau_l_{axis}_s")
    model = pc.discretize_zoh(pc.canal_tf(c, axis), DT)
    w0 = 0.2
    n = 600_000  # 600 s: twenty adaptation time constants
    y = pc.simulate_model(model, np.full(n, w0))
    t = np.arange(n) * DT
    np.testing.assert_allclose(y, _canal_step(t, w0, tl, c.tau_s_s, c.tau_a_s), rtol=0.0,
                               atol=1e-12)
    assert 0.85 * w0 < y.max() < w0  # unit mid-band gain: the peak comes close to w0
    # without adaptation (tau_a -> 1e6 s) the perceived velocity falls as exp(-t / tau_l)
    # once the cupula has risen (exp(-t / tau_s) < 5e-5 after 1 s)
    slow = pc.Canal(**{f"tau_l_{axis}_s": tl, "tau_s_s": c.tau_s_s, "tau_a_s": 1e6})
    z = pc.simulate_model(pc.discretize_zoh(pc.canal_tf(slow, axis), DT), np.full(20000, w0))
    k1, k2 = int(1.0 / DT), int(1.0 / DT + tl / DT)  # one tau_l apart
    assert z[k2] / z[k1] == pytest.approx(math.exp(-1.0), rel=1e-3)
    assert z[k1] == pytest.approx(w0 * tl / (tl - c.tau_s_s) * math.exp(-1.0 / tl), rel=1e-3)
    # double zero at s = 0: no sustained perception and zero net area (adaptation undershoot)
    assert abs(y[-1]) < 1e-6 * w0
    assert y.min() < 0.0
    assert abs(y.sum() * DT) < 1e-4 * w0 * tl


def test_zoh_matches_scipy_on_a_random_input() -> None:
    from scipy.linalg import expm
    from scipy.signal import cont2discrete, dlsim, tf2ss

    rng = np.random.default_rng(7)
    u = rng.standard_normal(20000)
    for ch in pc.CHANNELS:
        tf = pc.channel_tf(P, ch)
        model = pc.discretize_zoh(tf, DT)
        ad, bd, cd, dd, _ = cont2discrete(tf2ss(tf.num, tf.den), DT, method="zoh")
        np.testing.assert_allclose(model.ad, ad, rtol=0.0, atol=1e-14)
        np.testing.assert_allclose(model.bd, bd[:, 0], rtol=0.0, atol=1e-17)
        assert float(np.abs(dd).max()) == 0.0
        x0 = model.steady_state(float(u[0]))
        _, ref, _ = dlsim((ad, bd, cd, dd, DT), u, x0=x0)
        y = pc.simulate_model(model, u, x0)
        np.testing.assert_allclose(y, ref[:, 0], rtol=0.0, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(pc.perceive(P, ch, u, DT), y, rtol=0.0, atol=0.0)
    # the series matrix exponential itself, also for matrices that need squaring
    for scale in (1e-3, 1.0, 40.0):
        m = rng.standard_normal((4, 4)) * scale
        np.testing.assert_allclose(pc.expm(m), expm(m), rtol=1e-11, atol=1e-14)


def test_steady_start_holds_a_constant_input() -> None:
    """A constant stimulus from the first sample on is perceived constant (otolith: at the
    DC gain; canals: zero)."""
    y = pc.perceive(P, "fy", np.full(5000, 2.0), DT)
    np.testing.assert_allclose(y, 2.0 * P.otolith.gain, rtol=1e-11)
    r = pc.perceive(P, "yaw_rate", np.full(5000, 0.3), DT)
    assert float(np.abs(r).max()) < 1e-12


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="WMDS_NO_JIT=1: numba compilation is off")
def test_compiled_and_plain_recursion_agree() -> None:
    model = pc.discretize_zoh(pc.channel_tf(P, "roll_rate"), DT)
    u = np.random.default_rng(3).standard_normal(3000)
    outs = []
    for fn in (pc._run_model, pc._run_model.py_func):  # type: ignore[attr-defined]
        x = model.steady_state(0.5)
        y = np.empty(u.shape[0])
        fn(model.ad, model.bd, model.c, u, x, np.empty(3), y)
        outs.append(y)
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-13, atol=1e-16)


def test_bad_model_input_is_rejected() -> None:
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        pc.discretize_zoh(pc.channel_tf(P, "fx"), 0.0)
    with pytest.raises(ValueError, match="not strictly proper"):
        pc.tf_to_ss(pc.TransferFunction(num=(1.0, 0.0, 0.0), den=(1.0, 1.0)))
    model = pc.discretize_zoh(pc.channel_tf(P, "fx"), DT)
    with pytest.raises(ValueError, match=r"x0 must have shape \(2,\)"):
        pc.simulate_model(model, np.ones(3), np.zeros(3))


# -- metrics on constructed signals ---------------------------------------------------------

def test_identical_signals_have_no_error() -> None:
    s = np.sin(np.linspace(0.0, 20.0, 4000))
    m = pc.channel_metrics(s, s.copy(), 0.05, DT)
    assert m["rms_error"] == 0.0
    assert m["correlation"] == pytest.approx(1.0, abs=1e-15)
    assert m["false_cue_s"] == 0.0


def test_simulator_only_pulse_is_a_false_cue_of_its_duration() -> None:
    th = 0.063
    veh = np.zeros(5000)
    sim = np.zeros(5000)
    sim[1000:1750] = 2.0 * th  # 0.75 s above threshold, the vehicle feels nothing
    m = pc.channel_metrics(veh, sim, th, DT)
    assert m["false_cue_s"] == pytest.approx(0.75, abs=1e-12)
    assert m["correlation"] is None  # the vehicle's signal is constant
    assert m["rms_error"] == pytest.approx(2.0 * th * math.sqrt(750 / 5000), rel=1e-12)
    sim[1000:1750] = 0.9 * th  # below threshold: felt by nobody, no false cue
    assert pc.false_cue_s(veh, sim, th, DT) == 0.0


def test_false_cue_counts_opposite_sign_not_same_sign() -> None:
    th = 0.05
    veh = np.full(2000, 3.0 * th)
    sim = np.full(2000, 2.0 * th)
    assert pc.false_cue_s(veh, sim, th, DT) == 0.0  # both felt, same direction
    sim[500:1500] = -2.0 * th  # 1 s felt the other way round
    assert pc.false_cue_s(veh, sim, th, DT) == pytest.approx(1.0, abs=1e-12)
    # the vehicle felt and the simulator not: a missing cue, not a false one
    assert pc.false_cue_s(veh, np.zeros(2000), th, DT) == 0.0


def test_correlation_and_rms_of_known_pairs() -> None:
    t = np.arange(6000) * DT
    a = np.sin(2.0 * t) + 0.3 * np.cos(5.0 * t)
    assert pc.correlation(a, -a, 1e-9) == pytest.approx(-1.0, abs=1e-15)
    assert pc.correlation(a, 3.0 * a + 1.0, 1e-9) == pytest.approx(1.0, abs=1e-15)
    b = np.cos(2.0 * np.pi * t)  # 6 full periods: orthogonal to a sine of it
    assert pc.correlation(np.sin(2.0 * np.pi * t), b, 1e-9) == pytest.approx(0.0, abs=1e-12)
    assert pc.correlation(a, np.full(6000, 4.0), 1e-9) is None
    m = pc.channel_metrics(a, a + 0.25, 0.1, DT)
    assert m["rms_error"] == pytest.approx(0.25, rel=1e-12)


def test_score_sums_rms_in_threshold_units() -> None:
    per = {ch: {"rms_error": 2.0 * P.threshold.of(ch), "threshold": P.threshold.of(ch)}
           for ch in pc.CHANNELS}
    per["yaw_rate"]["rms_error"] = 0.0
    assert pc.score(per) == pytest.approx(8.0, rel=1e-12)


# -- a run ------------------------------------------------------------------------------------

def test_run_metrics_have_the_perception_keys_and_the_stimuli_are_consistent(
        tmp_path: Path) -> None:
    from plant.layout import Y
    from plant.params import GRAVITY_M_S2
    from wmds_service.control.layout import D
    from wmds_service.outputs import write_metrics
    from wmds_service.plots import write_plots
    from wmds_service.runner import prepare_job, run_job
    from wmds_service.scenarios.path_reference import jerk_magnitude

    # tilt coordination on, so the simulator's canals see the tilt rate
    result, m = run_job(prepare_job("tjunction", "dynCLC", 6.0, {"tilt.enabled": 1}))
    write_metrics(m, tmp_path)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    p = doc["perception"]
    assert set(p) == {*pc.CHANNELS, "score"}
    for ch in pc.CHANNELS:
        assert set(p[ch]) == {"unit", "threshold", "rms_error", "correlation", "false_cue_s"}
        assert math.isfinite(p[ch]["rms_error"]) and p[ch]["rms_error"] >= 0.0
        assert 0.0 <= p[ch]["false_cue_s"] <= doc["duration_s"]
        r = p[ch]["correlation"]
        assert r is None or -1.0 <= r <= 1.0
    assert p["score"] == pytest.approx(sum(p[ch]["rms_error"] / p[ch]["threshold"]
                                           for ch in pc.CHANNELS), rel=1e-12)
    assert p["pitch_rate"]["rms_error"] > 0.0  # the tjunction's braking is tilted into
    s = doc["simulated"]
    assert set(s) == {"jerk_p99_abs", "jerk_max_abs"}
    assert 0.0 < s["jerk_p99_abs"] <= s["jerk_max_abs"] < 1e3
    # the stimuli: the driver's specific force is perceived() (with g sin(tilt)), the tilt
    # rates integrate back to the tilt, and the jerk follows the reference's definition
    veh, sim = pc.stimuli(result)
    ax, ay, _ = result.perceived()
    np.testing.assert_array_equal(sim["fx"], ax)
    np.testing.assert_array_equal(sim["fy"], ay)
    dt = result.plant_params.solver.dt_s
    tilt_x = result.diagnostics[:, D.TILT_X].astype(np.float64)
    tilt_y = result.diagnostics[:, D.TILT_Y].astype(np.float64)
    assert float(np.abs(tilt_x).max()) > 1e-3
    np.testing.assert_allclose(np.cumsum(sim["pitch_rate"]) * dt, -(tilt_x - tilt_x[0]),
                               atol=1e-9)
    np.testing.assert_allclose(np.cumsum(sim["roll_rate"]) * dt, tilt_y - tilt_y[0], atol=1e-9)
    np.testing.assert_allclose(
        sim["fx"], result.outputs[:, Y.AX_TRUE] + GRAVITY_M_S2 * np.sin(tilt_x), rtol=1e-6)
    assert float(np.abs(GRAVITY_M_S2 * np.sin(tilt_x)).max()) > 0.01  # the tilt is in it
    assert np.all(veh["roll_rate"] == 0.0) and np.all(veh["pitch_rate"] == 0.0)
    np.testing.assert_array_equal(veh["fx"], result.reference.ax_m_s2[:result.n_steps])
    ref = result.reference
    assert doc["reference"]["jerk_p99_abs"] == pytest.approx(
        float(np.percentile(jerk_magnitude(ref), 99.0)), rel=1e-12)
    # perception.png
    paths = write_plots(result, tmp_path)
    assert tmp_path / "perception.png" in paths
    assert (tmp_path / "perception.png").stat().st_size > 10_000


def test_tilt_off_leaves_the_roll_and_pitch_channels_silent() -> None:
    from wmds_service.runner import prepare_job, run_job

    _, m = run_job(prepare_job("tjunction", "kinOLC", 3.0))
    p = m["perception"]
    for ch in ("roll_rate", "pitch_rate"):
        assert p[ch] == {"unit": "rad/s", "threshold": P.threshold.of(ch), "rms_error": 0.0,
                         "correlation": None, "false_cue_s": 0.0}
    assert p["yaw_rate"]["rms_error"] >= 0.0


def _cells(line: str) -> int:
    """Cells of a markdown table row (pipes escaped as \\| are text)."""
    return len(re.split(r"(?<!\\)\|", line.strip())) - 2


def test_reports_have_the_perception_columns() -> None:
    """``wmds scenarios-report`` and ``wmds reproduce`` tables: a perception-score column
    and the false-cue seconds of the five channels, from the run's metrics."""
    from wmds_service.runner import prepare_job, run_job
    from wmds_service.studies.reproduce import comparison_table
    from wmds_service.studies.scenarios_report import table

    _, m = run_job(prepare_job("tjunction", "dynCLC", 2.0))
    p = m["perception"]
    cells = f"{p['score']:.2f} | " + "/".join(f"{p[ch]['false_cue_s']:.1f}"
                                               for ch in pc.CHANNELS)
    assert pc.report_cells(m) == cells
    rep = table([{"scenario": "tjunction", "setup": "dynCLC", "metrics": m, "cueing": "off"},
                 {"scenario": "x", "setup": "dynCLC", "error": "boom"}]).splitlines()
    assert "| perception score | false cue s fx/fy/φ̇/θ̇/ψ̇ |" in rep[0]
    ncols = _cells(rep[0])
    assert all(_cells(line) == ncols for line in rep[1:])  # a well-formed markdown table
    assert f"| {cells} |" in rep[2]
    cmp = comparison_table([{"scenario": "tjunction", "setup": "dynCLC",
                             "cornering_stiffness_n_per_rad": 67000.0, "metrics": m}])
    head, delim, row = cmp.splitlines()
    assert head.endswith("| perception score | false cue s fx/fy/φ̇/θ̇/ψ̇ |")
    assert row.endswith(f"| {cells} |") and _cells(row) == _cells(head) == _cells(delim)
