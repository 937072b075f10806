"""Issue #11 session 6: the tire-offset feed-forward, the steer-lag correction and the crawl
misalignment bound (all on by default since session 6, benchmarks/results/jolt_s6.md).

The tire-offset feed-forward of the linear dynamic MC (``mc.tire_offset_feedforward``): the
plant tire gives a lateral force at zero slip (ply steer and conicity), which the linear
``c_alpha * alpha`` of eq. (4) leaves out. Reference: the plant's own tire (Magic Formula,
:func:`plant.tire.tire_forces`) at the steady transient slip the steer command leaves,
``vcy / |vcx|`` from the wheel velocity and the steer angle as the plant computes them
(``plant.model.plant_step``), rolling forward and backward.

The steer-lag correction (``mc.steer_lag_gain``, ``mc.steer_lag_limit_rad``): the steer demand
plus the gain times the clipped measured lag, against its definition.

The crawl misalignment bound (``mc.crawl_misalign_jerk_m_s3``): below the standstill speed the
blended steer target stays within m j sigma / (c_alpha v) of the velocity heading plus the
demanded slip; against that definition, and the transient-slip force rate it bounds against
the plant's own relaxation step (:func:`plant.tire_transient.transient_slips`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.params import ParameterError, PlantParams
from plant.plant_tire import load_plant_tire
from plant.tire import tire_forces
from plant.tire.evaluate import tire_cornering_stiffness
from wmds_service.control.layout import WS, C
from wmds_service.control.motion_control import tire_offset_slip, wheel_command
from wmds_service.control.params import SETUPS, build_control_vector, load_control_params


def _command(ff: int, vx: float, vy: float, fx: float, fy: float) -> tuple[float, float]:
    """(steer demand [rad], steady wheel-frame lateral tire force [N]) of one wheel rolling at
    (vx, vy) [m/s] with demand (fx, fy) [N], steer angle already on the velocity line."""
    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    fz = plant.static_wheel_load_n
    control = load_control_params(overrides={"mc.tire_offset_feedforward": ff})
    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    c[C.C_ALPHA] = tire_cornering_stiffness(tp, fz)  # the tire's own: the reference is exact
    theta = math.atan2(vy, vx)
    if abs(theta) > 0.5 * math.pi:  # rolling backward: the wheel stays on this side
        theta -= math.copysign(math.pi, theta)
    ws = np.zeros(WS.N)
    ws[WS.DELTA_DEM] = theta
    ws_new = ws.copy()
    delta, _, _, _ = wheel_command(c, tp, vx, vy, fx, fy, fz, ws, ws_new)
    vcx = math.cos(delta) * vx + math.sin(delta) * vy
    vcy = -math.sin(delta) * vx + math.cos(delta) * vy
    _, fy_tire, _ = tire_forces(tp, fz, 0.0, vcy / abs(vcx), 0.0, abs(vcx))
    return delta, fy_tire


@pytest.mark.parametrize("vx, vy", [(1.0, 0.0), (-1.0, 0.0), (1.2, 0.4), (-1.2, 0.4),
                                    (-0.9, -0.5)])
@pytest.mark.parametrize("demand", [(0.0, 0.0), (0.0, 300.0), (250.0, -180.0)])
def test_tire_offset_feedforward_gives_the_demanded_lateral_force(
    vx: float, vy: float, demand: tuple[float, float]
) -> None:
    """With the feed-forward the tire's steady lateral force is the demand's component normal
    to the wheel, rolling forward and backward; without it the zero-slip force (+47 N on
    the default tire at the static load) is added to it."""
    plant = PlantParams()
    fy0 = tire_forces(load_plant_tire(plant).as_array(), plant.static_wheel_load_n,
                      0.0, 0.0, 0.0, 1.0)[1]
    assert 40.0 < fy0 < 55.0  # the tire's ply steer / conicity force the test is about
    errors = {}
    for ff in (0, 1):
        delta, fy_tire = _command(ff, vx, vy, *demand)
        normal = -math.sin(delta) * demand[0] + math.cos(delta) * demand[1]
        errors[ff] = fy_tire - normal
    print(f"v ({vx}, {vy}), demand {demand}: lateral force error off {errors[0]:+.3f} N, "
          f"on {errors[1]:+.4f} N")
    # off: the zero-slip force is left in (to the tire's curvature at these slips)
    assert errors[0] == pytest.approx(fy0, rel=0.05)
    # on: gone but for the tire's curvature between the slips (all below 6 mrad) and the
    # demand's normal component moving with the shift that eq. (8) is not re-solved for
    # (|F| x 0.7 mrad, 0.2 N here); measured 0.02-0.9 N
    assert abs(errors[1]) < 0.025 * fy0


def test_tire_offset_slip_is_the_free_rolling_slip_angle() -> None:
    """The shift is the slip angle at which the tire gives no lateral force (the plant's
    free-rolling equilibrium, ``plant.model.free_rolling_slips``), turned to the MC's sign:
    counter-clockwise from the velocity rolling backward, clockwise rolling forward."""
    from plant.model import free_rolling_slips

    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    for fz in (2000.0, plant.static_wheel_load_n, 6000.0):
        c_alpha = tire_cornering_stiffness(tp, fz)
        _, alpha0 = free_rolling_slips(tp, fz, 1.0)
        fwd = tire_offset_slip(tp, c_alpha, fz, 1.0, 1.0)
        bwd = tire_offset_slip(tp, c_alpha, fz, 1.0, -1.0)
        assert bwd == -fwd
        # linear shift vs the MF's exact root: equal to the curvature (< 1 %)
        assert bwd == pytest.approx(alpha0, rel=0.01)
    assert tire_offset_slip(tp, 67_000.0, 3900.0, 0.0, 1.0) == 0.0  # at rest: nothing


def test_tire_offset_feedforward_on_by_default_and_checked() -> None:
    plant = PlantParams()
    assert load_control_params().mc.tire_offset_feedforward == 1
    c = build_control_vector(load_control_params(), plant, SETUPS["dynCLC"], full_scale=False)
    assert c[C.TIRE_OFFSET_FF] == 1.0
    off = load_control_params(overrides={"mc.tire_offset_feedforward": 0})
    assert build_control_vector(off, plant, SETUPS["dynCLC"], full_scale=False)[
        C.TIRE_OFFSET_FF] == 0.0
    with pytest.raises(ParameterError, match="mc.tire_offset_feedforward"):
        load_control_params(overrides={"mc.tire_offset_feedforward": 2})


# ------------------------------------------------------------- the steer-lag correction
def _steer_commands(gain: float, washout: int, speed: float,
                    lag_rad: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(steer demands u [rad] with the correction at ``gain``, the wheel command's demands
    without it) of one motion-control step: the base rolling straight at ``speed`` [m/s]
    under a small lateral command, the measured steer angles ``lag_rad`` behind the demand."""
    from plant.layout import U, Y
    from wmds_service.control.layout import CS, D
    from wmds_service.control.motion_control import MW, motion_control_step

    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    y = np.zeros(Y.N)
    out = []
    for k, meas in ((0.0, None), (gain, lag_rad)):
        control = load_control_params(overrides={"mc.steer_lag_gain": k,
                                                 "washout.enabled": washout})
        c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
        if meas is not None:
            for i in range(3):
                y[Y.STEER_ANGLE + i] = out[0][i] - meas[i]
        u = np.zeros(U.N)
        motion_control_step(np.zeros(CS.N), np.zeros(CS.N), c, tp, 0.1, 0.3, 0.05, speed,
                            0.0, speed, 0.0, 1.0, y, u, np.zeros(D.N), np.zeros(MW.N))
        out.append(u[U.STEER_ANGLE:U.STEER_ANGLE + 3].copy())
    return out[1], out[0]


def test_steer_lag_correction_adds_the_clipped_measured_lag() -> None:
    """u = demand + K * clip(demand - measured, +-limit), faded in with the wheel speed over
    mc.standstill_speed_m_s, washout on only; K = 0 leaves the demand as it is."""
    lag = (0.002, -0.030, 0.0004)
    mc = load_control_params().mc
    lim = mc.steer_lag_limit_rad
    assert (mc.steer_lag_gain, lim) == (3.0, 0.02)  # the defaults (jolt_s6.md)
    u, dem = _steer_commands(3.0, 1, 1.0, lag)
    np.testing.assert_allclose(u - dem, [3.0 * 0.002, -3.0 * lim, 3.0 * 0.0004], atol=1e-15)
    assert np.all(np.abs(dem) > 1e-4)  # the wheels do steer (a real demand)
    u0, dem0 = _steer_commands(0.0, 1, 1.0, lag)
    assert np.array_equal(u0, dem0) and np.array_equal(dem0, dem)
    # washout off (the paper's full-scale runs): not applied
    u_off, dem_off = _steer_commands(3.0, 0, 1.0, lag)
    assert np.array_equal(u_off, dem_off)
    # half the standstill speed: smoothstep(0.5) = 0.5 of it
    u_h, dem_h = _steer_commands(3.0, 1, 0.15, lag)
    np.testing.assert_allclose(u_h - dem_h, 0.5 * np.array([0.006, -0.06, 0.0012]),
                               atol=1e-15)
    with pytest.raises(ParameterError, match="mc.steer_lag_gain"):
        load_control_params(overrides={"mc.steer_lag_gain": -1.0})
    with pytest.raises(ParameterError, match="mc.steer_lag_limit_rad"):
        load_control_params(overrides={"mc.steer_lag_limit_rad": 0.0})


# ------------------------------------------------------ the crawl misalignment bound
def _crawl_target(j_mis: float, washout: int, vx: float, vy: float, fx: float, fy: float,
                  delta_prev: float) -> tuple[float, float, float]:
    """(steer target [rad], velocity heading plus the demanded slip [rad], the bound m j sigma /
    (c_alpha v) [rad]) of one wheel at (vx, vy) [m/s] under the demand (fx, fy) [N], the
    previous steer demand ``delta_prev``; the crawl steer bound off so the target is bare."""
    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    control = load_control_params(overrides={"mc.crawl_misalign_jerk_m_s3": j_mis,
                                             "washout.enabled": washout,
                                             "mc.steer_jerk_limit_m_s3": 0.0})
    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    fz = plant.static_wheel_load_n
    ws = np.zeros(WS.N)
    ws[WS.DELTA_DEM] = delta_prev
    ws_new = ws.copy()
    _, _, alpha_w, target = wheel_command(c, tp, vx, vy, fx, fy, fz, ws, ws_new)
    speed = math.hypot(vx, vy)
    w = 3.0 * (speed / c[C.V_STAND]) ** 2 - 2.0 * (speed / c[C.V_STAND]) ** 3
    base = math.atan2(vy, vx) + alpha_w / w  # alpha_w: the slip angle weighted by w
    e_max = j_mis * c[C.MASS] * c[C.SIGMA_Y] / (c[C.C_ALPHA] * speed)
    return target, base, e_max


def test_crawl_misalignment_bound_holds_the_target_near_the_velocity_heading() -> None:
    """A wheel creeping at 0.15 m/s along x with a 600 N demand at 60 deg to it: the blend
    alone turns the target 0.4-0.6 rad off the velocity line (toward the force direction);
    bounded it is exactly m j sigma / (c_alpha v) off (j = 2 m/s^3: 0.079 rad on the default
    platform), on the force's side; washout off or j = 0 leave the blend as it is."""
    assert load_control_params().mc.crawl_misalign_jerk_m_s3 == 2.0
    f = (600.0 * math.cos(1.05), 600.0 * math.sin(1.05))
    free, base, _ = _crawl_target(0.0, 1, 0.15, 0.0, *f, 0.0)
    assert 0.4 < free - base < 0.8
    tgt, base2, e_max = _crawl_target(2.0, 1, 0.15, 0.0, *f, 0.0)
    assert base2 == pytest.approx(base, abs=1e-12)
    assert e_max == pytest.approx(2.0 * 1200.0 * 0.33 / (67_000.0 * 0.15), rel=0.02)
    assert tgt - base == pytest.approx(e_max, abs=1e-12)
    # the other side: a demand at -60 deg
    tgt_n, base_n, _ = _crawl_target(2.0, 1, 0.15, 0.0, f[0], -f[1], 0.0)
    assert tgt_n - base_n == pytest.approx(-e_max, abs=1e-12)
    # within the bound the target is untouched: a slower wheel (larger bound)
    free_s, base_s, _ = _crawl_target(0.0, 1, 0.01, 0.0, *f, 0.0)
    tgt_s, _, e_s = _crawl_target(2.0, 1, 0.01, 0.0, *f, 0.0)
    assert abs(free_s - base_s) < e_s and tgt_s == free_s
    # washout off (the paper's full-scale runs): not applied
    assert _crawl_target(2.0, 0, 0.15, 0.0, *f, 0.0)[0] == _crawl_target(0.0, 0, 0.15, 0.0,
                                                                          *f, 0.0)[0]
    # at or above the standstill speed the target is eq. (8) exactly, no blend to bound
    assert _crawl_target(2.0, 1, 0.5, 0.0, *f, 0.0)[0] == _crawl_target(0.0, 1, 0.5, 0.0,
                                                                         *f, 0.0)[0]
    with pytest.raises(ParameterError, match="mc.crawl_misalign_jerk_m_s3"):
        load_control_params(overrides={"mc.crawl_misalign_jerk_m_s3": -1.0})


def test_the_bound_is_the_plant_tires_force_rate() -> None:
    """What the bound is for: a wheel rolling at v misaligned by e from its velocity builds
    lateral force at c_alpha v sin(e) / sigma in the plant (its transient slip step, from
    no deflection); at the bound e_max = m j sigma / (c_alpha v) that rate is m j, within the
    linearisation (sin e, the MF's slope against c_alpha, sigma at the static load)."""
    from plant.tire_transient import tire_relaxation_lengths, transient_slips

    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    fz = plant.static_wheel_load_n
    control = load_control_params()
    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    m, j = c[C.MASS], control.mc.crawl_misalign_jerk_m_s3
    dt = 1e-3
    for v in (0.05, 0.1, 0.2):
        e = j * m * c[C.SIGMA_Y] / (c[C.C_ALPHA] * v)
        vcx, vcy = v * math.cos(e), -v * math.sin(e)
        alpha1 = transient_slips(tp, fz, 0.0, 0.0, vcx, 0.0, vcy, dt)[1]
        fy0 = tire_forces(tp, fz, 0.0, 0.0, 0.0, vcx)[1]
        fy1 = tire_forces(tp, fz, 0.0, alpha1, 0.0, vcx)[1]
        rate = abs(fy1 - fy0) / dt
        assert rate == pytest.approx(m * j, rel=0.1), (v, rate)
    assert tire_relaxation_lengths(tp, fz)[1] == pytest.approx(c[C.SIGMA_Y], rel=0.02)
