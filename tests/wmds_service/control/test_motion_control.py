"""Per-wheel motion control (paper §3.2, eq. 1-8): kinematic and dynamic MC, the slip angle
of eq. (4), the standstill rule.

References are independent: hand-computed wheel velocities, a bracketing root finder for
eq. (4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from plant.layout import U, X
from plant.model import initial_state
from plant.params import PlantParams
from plant.plant_tire import load_plant_tire
from wmds_service.control.closed_loop import (
    CW,
    controller_step,
    initial_controller_state,
    initial_outputs,
)
from wmds_service.control.layout import CS, REF, D
from wmds_service.control.motion_control import solve_slip_angle, wheel_command
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    build_control_vector,
    load_control_params,
    static_loaded_radius_m,
)

# independent geometry and mass (paper Table 2)
G = 9.80665
IZZ_KG_M2 = 945.0 + 3 * 1.09  # platform + steer units: the moment the allocation produces
R_C = 2.54 / math.sqrt(3.0)
WX = np.array([R_C, -0.5 * R_C, -0.5 * R_C])
WY = np.array([0.0, 0.5 * math.sqrt(3.0) * R_C, -0.5 * math.sqrt(3.0) * R_C])
C_ALPHA = 67_000.0  # paper Table 1

# --------------------------------------------------------------------------- motion control
def _wheel_command(
    plant: PlantParams, control: ControlParams, vx: float, vy: float, fx: float, fy: float,
    delta_now: float, dynamic: float, root_mode: int = 0,
) -> tuple[float, float, float]:
    from plant.plant_tire import load_plant_tire
    from wmds_service.control.layout import WS, C
    from wmds_service.control.params import build_control_vector

    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    c[C.DYNAMIC] = dynamic
    c[C.C_ALPHA] = C_ALPHA
    c[C.ROOT_MODE] = root_mode
    ws = np.zeros(WS.N)
    ws[WS.DELTA_DEM] = delta_now
    ws_new = ws.copy()
    delta, torque, alpha, _ = wheel_command(c, load_plant_tire(plant).as_array(), vx, vy, fx, fy,
                                         0.0, ws, ws_new)
    assert ws_new[WS.KAPPA_PREV] == 0.0  # the linear slip model
    assert ws_new[WS.DELTA_DEM] == delta and ws_new[WS.ALPHA_PREV] == alpha
    return delta, torque, alpha


def test_kinematic_steer_follows_wheel_velocity(
    plant: PlantParams, control: ControlParams
) -> None:
    # CG velocity (3, 1) m/s, yaw rate 0.5 rad/s; v_i = v + r x p_i = (3 - 0.5 y_i, 1 + 0.5 x_i)
    # wheel 0 at (1.46647, 0):        (3.00000, 1.73323) -> atan2 = 0.5238947 rad
    # wheel 1 at (-0.73323, 1.27000): (2.36500, 0.63338) -> 0.2616742 rad
    # wheel 2 at (-0.73323, -1.27000): (3.63500, 0.63338) -> 0.1725135 rad
    hand = [(3.0, 1.0 + 0.5 * 1.4664697), (3.0 - 0.5 * 1.27, 1.0 - 0.5 * 0.7332349),
            (3.0 + 0.5 * 1.27, 1.0 - 0.5 * 0.7332349)]
    force = (400.0, 150.0)
    r_wheel = 0.15 - 1200.0 * G / 3.0 / 200_000.0  # R0 - static load / kz (Table 1)
    for i in range(3):
        vx, vy = 3.0 - 0.5 * WY[i], 1.0 + 0.5 * WX[i]
        np.testing.assert_allclose((vx, vy), hand[i], atol=1e-6)
        heading = math.atan2(vy, vx)
        assert heading == pytest.approx((0.5238947, 0.2616742, 0.1725135)[i], abs=1e-6)
        assert math.hypot(vx, vy) > control.mc.standstill_speed_m_s
        for delta_now in (heading, heading + 0.1, 0.0):
            delta, torque, alpha = _wheel_command(
                plant, control, vx, vy, *force, delta_now=delta_now, dynamic=0.0)
            # the hold term keeps a 1e-6 weight on the previous angle: <= 1e-6 rad bias
            assert delta == pytest.approx(heading, abs=1e-6)
            assert alpha == 0.0
            # eq. (6) + (1): force projected on the wheel direction times the loaded radius
            f_long = force[0] * math.cos(delta) + force[1] * math.sin(delta)
            assert torque == pytest.approx(f_long * r_wheel, rel=1e-9)
    # rolling backward keeps the wheel where it is (no half turn)
    delta, _, _ = _wheel_command(plant, control, -3.0, 0.0, -400.0, 0.0, 0.0, dynamic=0.0)
    assert delta == pytest.approx(0.0, abs=1e-6)
    # an unwrapped previous angle stays unwrapped
    delta, _, _ = _wheel_command(plant, control, 3.0, 1.0, 400.0, 0.0, 4 * math.pi, dynamic=0.0)
    assert delta == pytest.approx(4 * math.pi + math.atan2(1.0, 3.0), abs=1e-6)


@pytest.mark.parametrize("speed", [4.0, 12.2])
def test_kinematic_prediction_has_no_lead_in_a_steady_turn(
    plant: PlantParams, speed: float
) -> None:
    # A steady left turn at ay = 6 m/s^2, yaw rate r = ay / v, heading on the reference. The
    # kinematic MC predicts the wheel velocity in the rotating platform frame,
    # dv_b/dt = a_b - omega x v_b, which a steady turn leaves unchanged: each wheel is steered
    # exactly along its present velocity, slip angle zero, no lateral force. Open loop the
    # kinematic MC's lateral force then comes only from the mismatch ay_cmd - r v (measured on
    # horizontal8 kinOLC: produced/demanded normal acceleration 0.17 at 12-14 m/s, 1.6 at
    # 2-4 m/s), the limit behind kinOLC's speed/sideslip swing (README).
    control = load_control_params(overrides={"tilt.enabled": 0, "washout.enabled": 0,
                                             "mc.state_source": 1})
    ay = 6.0
    r = ay / speed
    cv = build_control_vector(control, plant, SETUPS["kinOLC"], full_scale=False)
    x = initial_state(plant, speed_m_s=speed, yaw_rate_rad_s=r)
    assert (x[X.PSI], x[X.VEL_X], x[X.VEL_Y], x[X.YAW_RATE]) == (0.0, speed, 0.0, r)
    cs = initial_controller_state(x, cv)
    y = initial_outputs(x)
    ref = np.zeros(REF.N)
    ref[REF.AY], ref[REF.YAW_RATE], ref[REF.SPEED] = ay, r, speed
    tp = load_plant_tire(plant).as_array()
    u, cs_new, d = np.zeros(U.N), np.zeros(CS.N), np.zeros(D.N)
    controller_step(cs, y, x, ref, cv, tp, u, cs_new, d, np.zeros(CW.N))
    assert d[D.AY_CMD] == ay and d[D.AX_CMD] == 0.0 and d[D.YAW_ACC_CMD] == 0.0
    for i in range(3):
        vx, vy = speed - r * WY[i], r * WX[i]  # the wheel's present velocity (hand)
        lead_over_ground = math.atan2(vy + control.mc.prediction_horizon_s * ay, vx)
        print(f"v {speed} wheel {i}: steer {u[3 + i]:.6f}, velocity heading "
              f"{math.atan2(vy, vx):.6f}, over-ground prediction {lead_over_ground:.6f}")
        assert u[3 + i] == pytest.approx(math.atan2(vy, vx), abs=1e-9)


def _root_eq4(f_mag: float, phi: float, sgn: float = 1.0) -> float:
    """Independent root of c alpha = sgn |F| sin(phi - alpha) (bracketed; unique since
    c > |F|; sgn = -1 for a wheel rolling backward)."""
    b = f_mag / C_ALPHA
    return brentq(lambda a: C_ALPHA * a - sgn * f_mag * math.sin(phi - a), -b - 1e-12,
                  b + 1e-12, xtol=1e-15, rtol=1e-15)


def _eq4_cases() -> list[tuple[float, float]]:
    return [(f_mag, float(phi)) for f_mag in (20.0, 150.0, 800.0, 2000.0, 3500.0)
            for phi in np.linspace(-math.pi + 0.01, math.pi - 0.01, 37)]


def test_dynamic_mc_slip_angle_is_the_eq4_root(control: ControlParams) -> None:
    worst_root = 0.0
    worst_disc = 0.0
    step = control.mc.discrete_step_rad
    tol = control.mc.root_tolerance_rad
    for f_mag, phi in _eq4_cases():
        alpha = solve_slip_angle(C_ALPHA, f_mag, phi, 1.0, tol, 0, step)
        root = _root_eq4(f_mag, phi)
        worst_root = max(worst_root, abs(alpha - root))
        assert alpha == pytest.approx(root, abs=2 * tol)
        # the paper's discrete search: within one step of the root
        alpha_d = solve_slip_angle(C_ALPHA, f_mag, phi, 1.0, tol, 1, step)
        worst_disc = max(worst_disc, abs(alpha_d - root))
        assert abs(alpha_d - root) <= step * (1 + 1e-9)
        # rolling backward (sgn = -1): the lateral component changes sign
        alpha_b = solve_slip_angle(C_ALPHA, f_mag, phi, -1.0, tol, 0, step)
        assert alpha_b == pytest.approx(_root_eq4(f_mag, phi, -1.0), abs=2 * tol)
    print(f"eq. (4): Newton vs brentq max {worst_root:.2e} rad; discrete search max offset "
          f"{worst_disc:.2e} rad (step {step})")


def test_dynamic_mc_slip_angle_residual(control: ControlParams) -> None:
    worst = 0.0
    for f_mag, phi in _eq4_cases():
        alpha = solve_slip_angle(C_ALPHA, f_mag, phi, 1.0, control.mc.root_tolerance_rad, 0,
                                 control.mc.discrete_step_rad)
        worst = max(worst, abs(C_ALPHA * alpha - f_mag * math.sin(phi - alpha)))
    print(f"eq. (4) residual: max {worst:.2e} N")
    assert worst < 1e-9


def test_dynamic_mc_steer_is_heading_plus_slip(plant: PlantParams, control: ControlParams) -> None:
    vx, vy = 8.0, 1.0
    heading = math.atan2(vy, vx)
    for fx, fy in [(300.0, 1500.0), (-600.0, -900.0), (0.0, 2500.0)]:
        delta, torque, alpha = _wheel_command(plant, control, vx, vy, fx, fy, heading, 1.0)
        phi = math.atan2(fy, fx) - heading
        ref = _root_eq4(math.hypot(fx, fy), math.atan2(math.sin(phi), math.cos(phi)))
        assert alpha == pytest.approx(ref, abs=1e-12)
        assert delta == pytest.approx(heading + ref, abs=1e-6)  # eq. (8)
        # the tire's lateral force c alpha plus the longitudinal force give the demand
        f_lat = C_ALPHA * alpha
        f_long = torque / static_loaded_radius_m(plant)
        fxy = (f_long * math.cos(delta) - f_lat * math.sin(delta),
               f_long * math.sin(delta) + f_lat * math.cos(delta))
        np.testing.assert_allclose(fxy, (fx, fy), rtol=1e-5, atol=0.05)


@pytest.mark.parametrize("dynamic", [0.0, 1.0])
def test_standstill_steer_is_continuous_in_speed(
    plant: PlantParams, control: ControlParams, dynamic: float
) -> None:
    speeds = np.arange(0.0, 1.0005, 0.001)
    for direction, force, delta_now in [
        (0.3, (300.0 * math.cos(1.2), 300.0 * math.sin(1.2)), 0.0),  # force off the velocity
        (2.0, (500.0, 0.0), 0.5),  # rolls backward relative to the wheel
        (-1.0, (150.0, -250.0), 7.0),  # unwrapped previous angle, force near the hold level
        (0.0, (0.0, 0.0), 1.0),  # no force at all
    ]:
        deltas = []
        for s in speeds:
            d, torque, alpha = _wheel_command(
                plant, control, s * math.cos(direction), s * math.sin(direction), *force,
                delta_now=delta_now, dynamic=dynamic)
            assert math.isfinite(d) and math.isfinite(torque) and math.isfinite(alpha)
            deltas.append(d)
        jumps = np.abs(np.diff(deltas))
        assert jumps.max() < 0.05, (direction, force, int(np.argmax(jumps)), jumps.max())


def test_standstill_without_force_holds_the_angle(
    plant: PlantParams, control: ControlParams
) -> None:
    for delta_now in (0.0, 1.234, -2.9, 7.5):
        for dynamic in (0.0, 1.0):
            d, torque, alpha = _wheel_command(plant, control, 0.0, 0.0, 0.0, 0.0, delta_now,
                                              dynamic)
            assert d == pytest.approx(delta_now, abs=1e-12)
            assert torque == 0.0 and alpha == 0.0
