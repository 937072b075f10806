"""Jolts and limit cycles at a crawl (issue #11 part 3): the speed-scheduled PI integral gains,
the wheel-spin damping, and the jerk of what the driver gets on traffic scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from plant.layout import X, Y
from plant.model import initial_state
from plant.params import load_plant_params
from plant.plant_tire import load_plant_tire
from wmds_service.control.closed_loop import (
    CW,
    controller_step,
    initial_controller_state,
    initial_outputs,
)
from wmds_service.control.layout import CS, REF, C, D
from wmds_service.control.params import build_control_vector, get_setup, load_control_params
from wmds_service.runner import prepare_job, run_job
from wmds_service.scenarios.path_reference import jerk_magnitude
from wmds_service.simulation import column


def _step(speed: float, overrides: dict, imu_ax: float = 0.0, wheel_speed_delta: float = 0.0,
          cs_set: dict | None = None, steer_meas: tuple[float, float, float] | None = None):
    """One dynCLC controller step at platform speed ``speed`` along x (ideal state source),
    with the previous ax demand 1 m/s^2 and the IMU reading ``imu_ax``; ``cs_set`` overrides
    controller-state entries, ``steer_meas`` the measured steer angles. Returns (cs_new, u, c,
    diagnostics, x)."""
    plant = load_plant_params()
    control = load_control_params(overrides={"mc.state_source": 1, **overrides})
    c = build_control_vector(control, plant, get_setup("dynCLC"),
                             full_scale=control.washout.enabled == 0)
    tp = load_plant_tire(plant).as_array()
    x = initial_state(plant, speed_m_s=speed)
    cs = initial_controller_state(x, c)
    cs[CS.AX_DEM_PREV] = 1.0
    for k, v in (cs_set or {}).items():
        cs[k] = v
    y = initial_outputs(x)
    y[Y.IMU_AX] = imu_ax
    if steer_meas is not None:
        for i in range(3):
            y[Y.STEER_ANGLE + i] = steer_meas[i]
    for i in range(3):
        y[Y.WHEEL_SPEED + i] += wheel_speed_delta
    ref = np.zeros(REF.N)
    ref[REF.SPEED] = speed
    u = np.zeros(6)
    cs_new = np.zeros(CS.N)
    d = np.zeros(D.N)
    controller_step(cs, y, x, ref, c, tp, u, cs_new, d, np.zeros(CW.N))
    return cs_new, u, c, d, x


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5, 3.0])
def test_ax_integral_gain_scales_with_speed_below_full_speed(speed: float) -> None:
    # error e = 1 - 0 for one step: the integrator holds leak * 0 + ks * Ki * e * dt
    cs_new, _, c, _, _ = _step(speed, {"washout.enabled": 1, "tilt.enabled": 0})
    ks = min(1.0, speed / c[C.KI_V_FULL])
    assert cs_new[CS.I_AX] == pytest.approx(ks * c[C.KI_AX] * 1.0 * c[C.DT], rel=1e-12)


def test_full_scale_runs_keep_the_constant_integral_gain() -> None:
    cs_new, _, c, _, _ = _step(0.5, {"washout.enabled": 0, "tilt.enabled": 0})
    assert cs_new[CS.I_AX] == pytest.approx(c[C.KI_AX] * c[C.DT], rel=1e-12)


@pytest.mark.parametrize("speed", [0.5, 2.0, 4.0, 6.0])
def test_spin_damping_torque_is_linear_in_the_measured_slip_velocity(speed: float) -> None:
    """A wheel-encoder reading dw higher changes each hub torque by -c w(v) r_l^2 dw, with
    w = 1 - smoothstep(v / v_sd) and r_l the loaded radius at the estimated load."""
    over = {"washout.enabled": 1, "tilt.enabled": 0}
    dw = 0.2  # rad/s
    _, u0, c, d, x = _step(speed, over)
    _, u1, _, _, _ = _step(speed, over, wheel_speed_delta=dw)
    for i in range(3):
        v_roll = np.cos(x[X.DELTA + i]) * speed  # straight ahead along x, no yaw rate
        t = min(1.0, abs(v_roll) / c[C.SPIN_DAMP_V])
        w = 1.0 - t * t * (3.0 - 2.0 * t)
        r_l = c[C.R0_TIRE] - d[D.FZ_EST + i] / c[C.K_TIRE]
        assert u1[i] - u0[i] == pytest.approx(-c[C.SPIN_DAMP] * w * r_l * r_l * dw, abs=1e-9)
    if speed >= c[C.SPIN_DAMP_V]:
        assert np.array_equal(u0[:3], u1[:3])


# the state before the jolt work: every crawl measure of issue #11 off
BEFORE = {"pi.ki_full_speed_m_s": 0, "mc.spin_damping_n_s_m": 0, "mc.steer_jerk_limit_m_s3": 0,
          "pi.realign_angle_rad": 0}


# the session-6 measures (tire-offset feed-forward, steer-lag correction, crawl misalignment
# bound; benchmarks/results/jolt_s6.md) switched off: the chain the gate and the steer bound
# were chosen on
S6_OFF = {"mc.tire_offset_feedforward": 0, "mc.steer_lag_gain": 0.0,
          "mc.crawl_misalign_jerk_m_s3": 0.0}


def _driver_jerk(scenario: str, params: dict | None = None):
    result, metrics = run_job(prepare_job(scenario, "dynCLC", params=params))
    ax, ay, _ = result.perceived()
    dt = result.plant_params.solver.dt_s
    return result, np.hypot(np.gradient(ax, dt), np.gradient(ay, dt)), metrics


def test_drive_off_jerk_within_bound_on_left_turn() -> None:
    """sumo-left-turn stops and drives off; the driver's jerk p99 stays within 2 x the
    reference's + 1 m/s^3 (before the fix: 15.4 against a bound of 7.6)."""
    result, j, metrics = _driver_jerk("sumo-left-turn")
    ref_p99 = float(np.percentile(jerk_magnitude(result.reference), 99.0))
    assert ref_p99 == pytest.approx(metrics["reference"]["jerk_p99_abs"])
    assert float(np.percentile(j, 99.0)) <= 2.0 * ref_p99 + 1.0


def _hf_rms(r, a: float, b: float) -> float:
    """RMS over a <= t < b of the > 10 Hz part of the driver's ax, ay: a zero-phase 4th-order
    Butterworth high-pass over the whole run (an FFT of the window alone measures the jump
    between the window's ends, 0.05-0.07 m/s^2 here, not ringing)."""
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, 10.0, "highpass", fs=1.0 / (r.t_s[1] - r.t_s[0]), output="sos")
    sel = (r.t_s >= a) & (r.t_s < b)
    ax, ay, _ = r.perceived()
    hx = sosfiltfilt(sos, ax)[sel]
    hy = sosfiltfilt(sos, ay)[sel]
    return float(np.sqrt(np.mean(hx * hx + hy * hy)))


def _iy_swing(r, a: float, b: float) -> float:
    sel = (r.t_s >= a) & (r.t_s < b)
    iy = column(r.diagnostics, D.AY_CMD) - column(r.diagnostics, D.AY_DEM)
    return float(np.ptp(iy[sel]))


def test_no_ringing_on_roundabout_after_the_fix() -> None:
    """hwenv-roundabout 15-18 s and 23-30 s, where the PI limit cycle and the spin/tread
    ringing were: with the crawl measures the high-frequency (> 10 Hz) part of the driver's
    ax, ay (RMS) is far below the state before the fix (every measure off)."""
    r_on, _, _ = _driver_jerk("hwenv-roundabout")
    r_off, _, _ = _driver_jerk("hwenv-roundabout", BEFORE)
    # measured: 15-18 s 0.0013 vs 0.054 m/s^2 (the ringing between the drive-offs), 23-30 s
    # 0.0003 vs 0.172 (the limit cycle); the defaults before the re-alignment gate 0.0021, 0.0002
    for a, b in ((15.0, 18.0), (23.0, 30.0)):
        assert _hf_rms(r_on, a, b) * 10.0 < _hf_rms(r_off, a, b)
    assert np.isfinite(column(r_on.states, X.POS_X)).all()


@pytest.mark.xfail(strict=True, reason="the steer bound (mc.steer_jerk_limit_m_s3) slows the "
                   "re-alignment and the ay integrator swings more: measured 15-18 s 1.69 "
                   "m/s^2 with the defaults, 2.10 with every crawl measure off; 23-30 s 0.97, "
                   "1.47 (the driver's jerk p99 is lower with them: 4.33 vs 60.3)")
def test_roundabout_ay_integrator_swing_between_the_drive_offs() -> None:
    r_on, _, _ = _driver_jerk("hwenv-roundabout")
    r_off, _, _ = _driver_jerk("hwenv-roundabout", BEFORE)
    for a, b in ((15.0, 18.0), (23.0, 30.0)):
        assert _iy_swing(r_on, a, b) * 1.5 < _iy_swing(r_off, a, b)


# --- steer-demand bound at a crawl (mc.steer_jerk_limit_m_s3) -------------------------------

F_RATE = 2.0 * 1200.0  # N/s: j = 2 m/s^3 on the 1200 kg platform
SIGMA = 0.33  # m
C_ALPHA = 67000.0  # N/rad
DT = 1e-3  # s


def test_bounded_steer_step_at_standstill_turns_the_force_at_the_rate_bound() -> None:
    from wmds_service.control.motion_control import bounded_steer_step

    # standstill: no slip force from the lag, only the turning force |F| d(delta)/dt counts
    for f_mag in (400.0, 1200.0, 3000.0):
        s = bounded_steer_step(1.0, F_RATE, f_mag, 0.0, 200.0, C_ALPHA, SIGMA, DT)
        assert s == pytest.approx(F_RATE / f_mag * DT, rel=1e-12)
        assert f_mag * s / DT == pytest.approx(F_RATE, rel=1e-12)  # the force rate itself
        assert bounded_steer_step(-1.0, F_RATE, f_mag, 0.0, 200.0, C_ALPHA, SIGMA, DT) == -s
    # below the floor force the floor sets the rate; a step within the bound passes unchanged
    assert bounded_steer_step(1.0, F_RATE, 50.0, 0.0, 200.0, C_ALPHA, SIGMA, DT) == (
        pytest.approx(F_RATE / 200.0 * DT, rel=1e-12))
    assert bounded_steer_step(1e-4, F_RATE, 1200.0, 0.0, 200.0, C_ALPHA, SIGMA, DT) == 1e-4


@pytest.mark.parametrize("speed", [0.05, 0.3, 1.0, 3.0])
def test_bounded_steer_step_keeps_a_rolling_wheel_within_its_slip_lag(speed: float) -> None:
    """A wheel rolling at v may lag its target by at most f_rate sigma / (c_alpha v): the
    lateral force it then builds, c_alpha v lag / sigma, is the bound f_rate itself."""
    from wmds_service.control.motion_control import bounded_steer_step

    allowance = F_RATE * SIGMA / (C_ALPHA * speed)
    s_rot = F_RATE / 1200.0 * DT
    for want in (0.2, 0.8, -1.5):
        s = bounded_steer_step(want, F_RATE, 1200.0, speed, 200.0, C_ALPHA, SIGMA, DT)
        lag = abs(want - s)
        if abs(want) - allowance > s_rot:
            assert lag == pytest.approx(allowance, rel=1e-9)
            assert C_ALPHA * speed * lag / SIGMA == pytest.approx(F_RATE, rel=1e-9)
        else:
            assert abs(s) == pytest.approx(min(abs(want), s_rot), rel=1e-12)
        assert np.sign(s) == np.sign(want) and abs(s) <= abs(want)


def _wheel_at_rest(overrides: dict, f_dir: float) -> float:
    """Steer demand of one wheel at rest (angle 0) for a 1200 N demand at ``f_dir``."""
    from wmds_service.control.layout import WS
    from wmds_service.control.motion_control import wheel_command

    plant = load_plant_params()
    control = load_control_params(overrides=overrides)
    c = build_control_vector(control, plant, get_setup("dynCLC"),
                             full_scale=control.washout.enabled == 0)
    tp = load_plant_tire(plant).as_array()
    ws = np.zeros(WS.N)
    ws_new = ws.copy()
    f = 1200.0
    delta, _, _, _ = wheel_command(c, tp, 0.0, 0.0, f * np.cos(f_dir), f * np.sin(f_dir), 4000.0,
                                ws, ws_new)
    assert ws_new[WS.DELTA_DEM] == delta  # what the next step starts from
    return float(delta)


def test_wheel_at_rest_turns_toward_its_force_at_the_bounded_rate_only_with_washout() -> None:
    on = _wheel_at_rest({"washout.enabled": 1}, 1.0)
    c = build_control_vector(load_control_params(), load_plant_params(), get_setup("dynCLC"),
                             full_scale=False)
    assert on == pytest.approx(c[C.STEER_JERK] * c[C.MASS] / 1200.0 * c[C.DT], rel=1e-12)
    # off (or washout off): the demand goes to the force direction in one step (eq. 7/8 blend)
    for over in ({"washout.enabled": 1, "mc.steer_jerk_limit_m_s3": 0.0},
                 {"washout.enabled": 0}):
        assert _wheel_at_rest(over, 1.0) == pytest.approx(1.0, abs=1e-5)


def test_full_scale_run_is_unchanged_by_the_steer_bound() -> None:
    """Washout off (paper §4 runs): bit-identical states with and without the bound."""
    def states(j: float) -> np.ndarray:
        result, _ = run_job(prepare_job("horizontal8", "dynCLC", duration_s=8.0,
                                        params={"mc.steer_jerk_limit_m_s3": j}))
        return np.asarray(result.states)

    assert np.array_equal(states(0.0), states(2.0))


def test_steer_bound_lowers_roundabout_jerk_and_intersection_yaw_error() -> None:
    """What the steer bound still does with the re-alignment gate (before the gate it was what
    brought hwenv-roundabout within the jerk target, 7.33 vs 9.62): measured roundabout jerk p99
    4.33 m/s^3 with it, 5.72 without (target 7.97); hwenv-intersection RMS yaw-acceleration
    error 0.4287 with it, 0.476 without (0.4282 before the jolt work). Measured on the chain
    without the session-6 measures (S6_OFF); with them the intersection's yaw error is 0.379
    with the bound and 0.386 without, the roundabout's p99 as above within 10 %."""
    _, j_on, metrics = _driver_jerk("hwenv-roundabout", S6_OFF)
    _, j_off, _ = _driver_jerk("hwenv-roundabout", {**S6_OFF, "mc.steer_jerk_limit_m_s3": 0.0})
    target = 2.0 * metrics["reference"]["jerk_p99_abs"] + 1.0
    p_on, p_off = float(np.percentile(j_on, 99.0)), float(np.percentile(j_off, 99.0))
    assert p_on <= target and p_on < 0.9 * p_off
    _, _, m_on = _driver_jerk("hwenv-intersection", S6_OFF)
    _, _, m_off = _driver_jerk("hwenv-intersection",
                               {**S6_OFF, "mc.steer_jerk_limit_m_s3": 0.0})
    assert m_on["errors"]["yaw_acc"]["rms"] < 0.95 * m_off["errors"]["yaw_acc"]["rms"]


# --- re-alignment gate of the PI integrators (pi.realign_angle_rad, pi.realign_leak_s) -------

def test_realign_gate_is_one_minus_smoothstep_of_the_steer_gap() -> None:
    from wmds_service.control.feedback import realign_gate

    assert realign_gate(0.0, 0.1) == 1.0
    assert realign_gate(0.05, 0.1) == pytest.approx(0.5, abs=1e-15)
    assert realign_gate(0.025, 0.1) == pytest.approx(1.0 - (0.0625 * 3.0 - 2.0 * 0.015625),
                                                     rel=1e-15)
    assert realign_gate(0.1, 0.1) == 0.0 and realign_gate(1.3, 0.1) == 0.0
    g = [realign_gate(m, 0.1) for m in np.linspace(0.0, 0.12, 25)]
    assert all(a >= b for a, b in zip(g, g[1:], strict=False))


@pytest.mark.parametrize("mis", [0.0, 0.03, 0.05, 0.2])
def test_integrators_stop_and_leak_while_the_wheels_re_align(mis: float) -> None:
    """With the previous step's steer gap ``mis``: each integrator i -> (leak - (1 - g) dt /
    T_realign) i + g ks Ki e dt, g = 1 - smoothstep(mis / realign_angle), the yaw integrator
    with g alone (no speed schedule); the standstill leak 1 - dt / 0.5 s (1 - v / v_low)."""
    i0 = {CS.I_AX: 0.8, CS.I_AY: -0.6, CS.I_YAW: 0.4, CS.STEER_MIS: mis}
    v = 1.0
    cs_new, _, c, _, _ = _step(v, {"washout.enabled": 1, "tilt.enabled": 0}, cs_set=i0)
    dt = c[C.DT]
    t = min(mis / c[C.REALIGN_RAD], 1.0)
    g = 1.0 - t * t * (3.0 - 2.0 * t)
    ks = v / c[C.KI_V_FULL]
    leak = 1.0 - dt / 0.5 * (1.0 - v / c[C.V_LOW]) - (1.0 - g) * dt / c[C.REALIGN_LEAK_S]
    assert cs_new[CS.I_AX] == pytest.approx(leak * 0.8 + g * ks * c[C.KI_AX] * 1.0 * dt,
                                            rel=1e-12)
    assert cs_new[CS.I_AY] == pytest.approx(leak * -0.6, rel=1e-12)  # e_y = 0
    assert cs_new[CS.I_YAW] == pytest.approx(leak * 0.4, rel=1e-12)  # e_yaw = 0
    if mis >= c[C.REALIGN_RAD]:  # stopped: nothing integrates, every integrator shrinks
        assert abs(cs_new[CS.I_AX]) < 0.8 and abs(cs_new[CS.I_YAW]) < 0.4


def test_full_scale_integrators_ignore_the_steer_gap() -> None:
    """Washout off (paper runs): the gate does not act, whatever the steer gap."""
    i0 = {CS.I_AX: 0.8, CS.STEER_MIS: 0.5}
    a, _, c, _, _ = _step(1.0, {"washout.enabled": 0, "tilt.enabled": 0}, cs_set=i0)
    b, _, _, _, _ = _step(1.0, {"washout.enabled": 0, "tilt.enabled": 0},
                          cs_set={**i0, CS.STEER_MIS: 0.0})
    assert np.array_equal(a[[CS.I_AX, CS.I_AY, CS.I_YAW]], b[[CS.I_AX, CS.I_AY, CS.I_YAW]])
    dt = c[C.DT]
    leak = 1.0 - dt / 0.5 * (1.0 - 1.0 / c[C.V_LOW])
    assert a[CS.I_AX] == pytest.approx(leak * 0.8 + c[C.KI_AX] * dt, rel=1e-12)


def test_a_model_predictive_step_has_its_own_schedule_and_no_gate() -> None:
    """Under an MPC plan (classical_step False) the ax integrator takes the gain schedule of
    pi.ki_full_speed_mpc_m_s and no re-alignment gate: with the steer gap far past
    pi.realign_angle_rad a classical step integrates nothing, an MPC step (v / v_full_mpc)
    Ki e dt."""
    from wmds_service.control.feedback import pi_rejection

    _, _, c, _, _ = _step(1.0, {"washout.enabled": 1, "tilt.enabled": 0})
    assert c[C.KI_V_FULL_MPC] != c[C.KI_V_FULL]
    cs = np.zeros(CS.N)
    cs[CS.AX_DEM_PREV] = 1.0
    cs[CS.STEER_MIS] = 5.0 * c[C.REALIGN_RAD]
    y = np.zeros(Y.N)
    out = {}
    for classical in (True, False):
        cs_new = np.zeros(CS.N)
        pi_rejection(cs, cs_new, y, c, 1.0, 0.0, 0.0, 0.0, classical)
        out[classical] = cs_new[CS.I_AX]
    assert out[True] == 0.0
    assert out[False] == pytest.approx(1.0 / c[C.KI_V_FULL_MPC] * c[C.KI_AX] * c[C.DT],
                                       rel=1e-12)


def test_steer_gap_is_the_largest_target_minus_measured_angle() -> None:
    """Rolling straight at 3 m/s, the washout braking along x: every wheel's target is 0
    (eq. 8: velocity heading 0, no lateral force; the tire-offset feed-forward, which shifts
    it by the tire's 0.7 mrad free-rolling slip, off); with the encoders at 0.05, -0.2,
    0.1 rad the gap is 0.2 rad, recorded (D.STEER_MIS) and kept for the next step's PI."""
    cs_new, _, _, d, _ = _step(3.0, {"washout.enabled": 1, "tilt.enabled": 0,
                                     "mc.tire_offset_feedforward": 0},
                               steer_meas=(0.05, -0.2, 0.1))
    assert d[D.STEER_MIS] == pytest.approx(0.2, abs=1e-12)
    assert cs_new[CS.STEER_MIS] == d[D.STEER_MIS]


def test_integrators_only_shrink_while_the_wheels_re_align_on_u_turn() -> None:
    """sumo-u-turn (drive-offs from standstill): on every step whose previous steer gap is at
    least pi.realign_angle_rad, no integrator grows (an exact property of the gate)."""
    result, _ = run_job(prepare_job("sumo-u-turn", "dynCLC"))
    c = result.control_params.pi
    mis = column(result.diagnostics, D.STEER_MIS)
    iy = column(result.diagnostics, D.AY_CMD) - column(result.diagnostics, D.AY_DEM)
    ix = column(result.diagnostics, D.AX_CMD) - column(result.diagnostics, D.AX_DEM)
    gated = np.flatnonzero(mis[:-1] >= c.realign_angle_rad) + 1
    assert gated.size > 100  # the drive-offs re-align the wheels for > 0.1 s
    for i in (ix, iy):
        assert (np.abs(i[gated]) <= np.abs(i[gated - 1]) + 1e-6).all()  # float32 record


def test_jerk_bound_on_intersection_needs_the_realign_gate() -> None:
    """hwenv-intersection (dynCLC), the worst traffic scenario: without the session-6
    measures, measured jerk p99 6.46 m/s^3 with the gate, 14.5 without (the integrators
    gathered the re-alignments' error and released it when the wheels arrived), against
    2 x reference + 1 = 8.58. With them (the defaults) 5.89 with the gate, 9.98 without."""
    _, j_on, metrics = _driver_jerk("hwenv-intersection", S6_OFF)
    _, j_off, _ = _driver_jerk("hwenv-intersection", {**S6_OFF, "pi.realign_angle_rad": 0.0})
    target = 2.0 * metrics["reference"]["jerk_p99_abs"] + 1.0
    assert float(np.percentile(j_on, 99.0)) <= target < float(np.percentile(j_off, 99.0))
    assert metrics["simulated"]["jerk_p99_abs"] == pytest.approx(
        float(np.percentile(j_on, 99.0)), rel=1e-6)
    _, j_def, _ = _driver_jerk("hwenv-intersection")
    _, j_def_off, _ = _driver_jerk("hwenv-intersection", {"pi.realign_angle_rad": 0.0})
    assert float(np.percentile(j_def, 99.0)) <= target < float(np.percentile(j_def_off, 99.0))


def test_full_scale_run_is_unchanged_by_the_realign_gate() -> None:
    """Washout off (paper §4 runs, horizontal8's default): bit-identical states with the
    re-alignment gate and the speed schedule at their defaults and switched off."""
    def states(params: dict) -> np.ndarray:
        result, _ = run_job(prepare_job("horizontal8", "dynCLC", duration_s=8.0, params=params))
        assert result.control_params.washout.enabled == 0
        return np.asarray(result.states)

    assert np.array_equal(states({}), states({"pi.realign_angle_rad": 0.0,
                                              "pi.ki_full_speed_m_s": 0.0}))


def _states(scenario: str, setup: str, params: dict | None = None) -> np.ndarray:
    """The plant states of a library run."""
    result, _ = run_job(prepare_job(scenario, setup, params=params))
    return result.states

@pytest.mark.parametrize("scenario", ["sumo-reverse-park", "hwenv-roundabout"])
def test_session6_measures_act_on_the_dynamic_mc_only(scenario: str) -> None:
    """The steer-lag correction and the crawl misalignment bound were measured on the dynamic
    MC (dynCLC) and are not applied to the kinematic MC, whose steer demand is the predicted
    motion's heading: there they made the crawl ring (sumo-reverse-park kinOLC steer-rate peak
    0.41 -> 4.36 rad/s, hwenv-roundabout kinOLC RMS yaw-acceleration error 0.29 -> 1.02). With
    them switched off a kinOLC run is the same bit for bit; a dynCLC run is not."""
    assert np.array_equal(_states(scenario, "kinOLC"), _states(scenario, "kinOLC", S6_OFF))
    assert not np.array_equal(_states(scenario, "dynCLC"), _states(scenario, "dynCLC", S6_OFF))


def test_session6_measures_leave_full_scale_runs_alone() -> None:
    """Full scale (washout off, the paper's comparison): the three session-6 measures do not
    act, so `wmds reproduce` keeps eq. (8) as it stands (the tire-offset feed-forward had moved
    tjunction dynOLC's RMS ay error 0.308 -> 0.108 and horizontal8 dynCLC's 0.079 -> 0.080)."""
    assert np.array_equal(_states("tjunction", "dynCLC"), _states("tjunction", "dynCLC", S6_OFF))
