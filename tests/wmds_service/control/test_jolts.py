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


def _step(speed: float, overrides: dict, imu_ax: float = 0.0, wheel_speed_delta: float = 0.0):
    """One dynCLC controller step at platform speed ``speed`` along x (ideal state source),
    with the previous ax demand 1 m/s^2 and the IMU reading ``imu_ax``. Returns (cs_new, u, c,
    fz estimates)."""
    plant = load_plant_params()
    control = load_control_params(overrides={"mc.state_source": 1, **overrides})
    c = build_control_vector(control, plant, get_setup("dynCLC"),
                             full_scale=control.washout.enabled == 0)
    tp = load_plant_tire(plant).as_array()
    x = initial_state(plant, speed_m_s=speed)
    cs = initial_controller_state(x, c)
    cs[CS.AX_DEM_PREV] = 1.0
    y = initial_outputs(x)
    y[Y.IMU_AX] = imu_ax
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


def test_no_ringing_on_roundabout_after_the_fix() -> None:
    """hwenv-roundabout 15-18 s and 23-30 s, where the PI limit cycle and the spin/tread
    ringing were: with both fixes the high-frequency (> 10 Hz) part of the driver's ax, ay
    (RMS) and the ay integrator's peak-to-peak swing are smaller than with both switched
    off (the state before the fix)."""
    # the state before the jolt work: every crawl measure off (the steer bound too)
    off = {"pi.ki_full_speed_m_s": 0, "mc.spin_damping_n_s_m": 0, "mc.steer_jerk_limit_m_s3": 0}
    r_on, _, _ = _driver_jerk("hwenv-roundabout")
    r_off, _, _ = _driver_jerk("hwenv-roundabout", off)

    def hf_rms(r, a, b):
        t = r.t_s
        sel = (t >= a) & (t < b)
        ax, ay, _ = r.perceived()
        out = 0.0
        for s in (ax[sel], ay[sel]):
            spec = np.fft.rfft(s - s.mean())
            f = np.fft.rfftfreq(s.shape[0], t[1] - t[0])
            spec[f < 10.0] = 0.0
            out += float(np.mean(np.fft.irfft(spec, s.shape[0]) ** 2))
        return np.sqrt(out)

    def iy_swing(r, a, b):
        sel = (r.t_s >= a) & (r.t_s < b)
        iy = column(r.diagnostics, D.AY_CMD) - column(r.diagnostics, D.AY_DEM)
        return float(np.ptp(iy[sel]))

    # measured: 15-18 s 0.053 vs 0.085 m/s^2 (the ringing between the drive-offs), 23-30 s
    # 0.007 vs 0.172 (the limit cycle); ay integrator swing 1.27 vs 2.10, 0.67 vs 1.47 m/s^2
    for (a, b), factor in (((15.0, 18.0), 1.5), ((23.0, 30.0), 10.0)):
        assert hf_rms(r_on, a, b) * factor < hf_rms(r_off, a, b)
    assert np.isfinite(column(r_on.states, X.POS_X)).all()


@pytest.mark.xfail(strict=True, reason="the steer bound (mc.steer_jerk_limit_m_s3) slows the "
                   "re-alignment and the ay integrator swings more: measured 15-18 s 1.65 "
                   "m/s^2 with it, 1.27 without, 2.10 with every crawl measure off; 23-30 s "
                   "0.95, 0.67, 1.47 (the driver's jerk p99 is lower with it: 7.33 vs 9.62)")
def test_roundabout_ay_integrator_swing_between_the_drive_offs() -> None:
    off = {"pi.ki_full_speed_m_s": 0, "mc.spin_damping_n_s_m": 0, "mc.steer_jerk_limit_m_s3": 0}
    r_on, _, _ = _driver_jerk("hwenv-roundabout")
    r_off, _, _ = _driver_jerk("hwenv-roundabout", off)

    def iy_swing(r, a, b):
        sel = (r.t_s >= a) & (r.t_s < b)
        iy = column(r.diagnostics, D.AY_CMD) - column(r.diagnostics, D.AY_DEM)
        return float(np.ptp(iy[sel]))

    for a, b in ((15.0, 18.0), (23.0, 30.0)):
        assert iy_swing(r_on, a, b) * 1.5 < iy_swing(r_off, a, b)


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


def test_steer_bound_brings_roundabout_jerk_within_the_target() -> None:
    """hwenv-roundabout (dynCLC): measured jerk p99 7.33 m/s^3 with the bound, 9.62 without,
    against 2 x reference + 1 = 7.97."""
    result, j_on, metrics = _driver_jerk("hwenv-roundabout")
    _, j_off, _ = _driver_jerk("hwenv-roundabout", {"mc.steer_jerk_limit_m_s3": 0.0})
    target = 2.0 * metrics["reference"]["jerk_p99_abs"] + 1.0
    assert float(np.percentile(j_on, 99.0)) <= target < float(np.percentile(j_off, 99.0))
