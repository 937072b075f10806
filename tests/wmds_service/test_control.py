"""The control chain (SPEC §3-§6): allocation, wheel loads, kinematic and dynamic MC, the
standstill rule, tilt coordination, washout, the paper maneuvers, plain vs compiled.

References are independent: numpy solves of the support equations, scipy SLSQP for the
min-max distribution, hand-computed wheel velocities, a bracketing root finder for eq. (4).
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from plant import _jit
from plant import model as plant_model
from plant.layout import U, X
from plant.model import initial_state
from plant.params import PlantParams, load_plant_params
from plant.plant_tire import load_plant_tire
from plant.tire import TireParameters, mf52_forces
from wmds_service import simulation as simulation_module
from wmds_service.control import params as control_params_module
from wmds_service.control.allocation import DISTRIBUTE_WORK, distribute_forces, wheel_loads
from wmds_service.control.closed_loop import (
    CW,
    controller_step,
    initial_controller_state,
    initial_outputs,
)
from wmds_service.control.cueing import tilt_track
from wmds_service.control.layout import CS, REF, D
from wmds_service.control.motion_control import solve_slip_angle, wheel_command
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    build_control_vector,
    load_control_params,
    static_loaded_radius_m,
)
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.paper import build_paper_reference, build_reference
from wmds_service.simulation import SimulationResult, simulate

REPO = Path(__file__).resolve().parents[2]

# independent geometry and mass (paper Table 2)
G = 9.80665
MASS_KG = 1200.0
IZZ_KG_M2 = 945.0 + 3 * 1.09  # platform + steer units: the moment the allocation produces
CG_HEIGHT_M = 0.48
R_C = 2.54 / math.sqrt(3.0)
WX = np.array([R_C, -0.5 * R_C, -0.5 * R_C])
WY = np.array([0.0, 0.5 * math.sqrt(3.0) * R_C, -0.5 * math.sqrt(3.0) * R_C])
C_ALPHA = 67_000.0  # paper Table 1
NO_CAP = 10.0  # friction-limit argument that never scales the distribution down


@pytest.fixture(scope="module")
def plant() -> PlantParams:
    return load_plant_params()


@pytest.fixture(scope="module")
def control() -> ControlParams:
    return load_control_params()


# --------------------------------------------------------------------------- helpers
def _newton_loads_numpy(ax: float, ay: float) -> np.ndarray:
    a = np.vstack([np.ones(3), WX, WY])
    b = np.array([MASS_KG * G, -MASS_KG * CG_HEIGHT_M * ax, -MASS_KG * CG_HEIGHT_M * ay])
    return np.linalg.solve(a, b)


def _kernel_loads(ax: float, ay: float) -> np.ndarray:
    a = np.vstack([np.ones(3), WX, WY])
    out = np.empty(3)
    wheel_loads(ax, ay, MASS_KG, G, CG_HEIGHT_M, np.linalg.inv(a).ravel(), out)
    return out


def _allocate(
    fx: float, fy: float, mz: float, fz: np.ndarray, iterations: int = 30, mu: float = NO_CAP
) -> tuple[float, np.ndarray]:
    f = np.empty(6)
    weights = np.zeros(3)  # reweighting state: cold start
    util = distribute_forces(fx, fy, mz, np.asarray(fz, dtype=np.float64), WX, WY,
                             iterations, mu, f, weights, np.empty(DISTRIBUTE_WORK))
    return float(util), f.reshape(3, 2)


def _residual(f: np.ndarray, fx: float, fy: float, mz: float) -> np.ndarray:
    return np.array([
        f[:, 0].sum() - fx, f[:, 1].sum() - fy, np.sum(WX * f[:, 1] - WY * f[:, 0]) - mz])


def _utilisation(f: np.ndarray, fz: np.ndarray) -> np.ndarray:
    return np.hypot(f[:, 0], f[:, 1]) / fz


def _minmax_slsqp(fx: float, fy: float, mz: float, fz: np.ndarray) -> float:
    """min t s.t. the three equations and |F_i| <= t Fz_i (smooth: squared), from the
    minimum-norm solution: an independent solution of the min-max distribution."""
    a = np.zeros((3, 6))
    for i in range(3):
        a[0, 2 * i] = 1.0
        a[1, 2 * i + 1] = 1.0
        a[2, 2 * i] = -WY[i]
        a[2, 2 * i + 1] = WX[i]
    b = np.array([fx, fy, mz])
    f0 = np.linalg.pinv(a) @ b
    t0 = float(_utilisation(f0.reshape(3, 2), fz).max())
    scale = t0 if t0 > 0 else 1.0

    def util_margin(z: np.ndarray) -> np.ndarray:
        f = z[:6].reshape(3, 2)
        return (z[6] * fz / scale) ** 2 - (f[:, 0] ** 2 + f[:, 1] ** 2) / scale**2

    res = minimize(
        lambda z: z[6], np.r_[f0, t0], method="SLSQP",
        constraints=[{"type": "eq", "fun": lambda z: (a @ z[:6] - b) / scale},
                     {"type": "ineq", "fun": util_margin}],
        options={"ftol": 1e-15, "maxiter": 1000},
    )  # fmt: skip
    assert np.abs(a @ res.x[:6] - b).max() < 1e-6 * max(1.0, np.abs(b).max())
    return float(max(res.x[6], _utilisation(res.x[:6].reshape(3, 2), fz).max()))


def _random_demands(n: int, seed: int, yaw_ratio: tuple[float, float]) -> list[tuple]:
    """(ax, ay, fx, fy, mz, Newton loads): CG accelerations up to 6 m/s^2 and a yaw moment
    of |mz| = ratio * |F| * R_c (ratio drawn from ``yaw_ratio``)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ax, ay = rng.uniform(-6.0, 6.0, 2)
        fx, fy = MASS_KG * ax, MASS_KG * ay
        ratio = rng.uniform(*yaw_ratio)
        mz = ratio * math.hypot(fx, fy) * R_C * rng.choice([-1.0, 1.0])
        out.append((ax, ay, fx, fy, mz, _newton_loads_numpy(ax, ay)))
    return out


# --------------------------------------------------------------------------- wheel loads
def test_wheel_loads_match_numpy_support_solve() -> None:
    rng = np.random.default_rng(0)
    worst = 0.0
    for ax, ay in [(0.0, 0.0), (4.0, 0.0), (0.0, -6.0), *rng.uniform(-8, 8, (200, 2))]:
        mine = _kernel_loads(ax, ay)
        ref = _newton_loads_numpy(ax, ay)
        worst = max(worst, float(np.abs(mine - ref).max()))
        np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-9)
    print(f"wheel_loads vs numpy: max |diff| {worst:.2e} N")
    np.testing.assert_allclose(_kernel_loads(0.0, 0.0), MASS_KG * G / 3.0, rtol=1e-14)
    # braking (ax < 0) loads the front wheel 0
    assert _kernel_loads(-4.0, 0.0)[0] > MASS_KG * G / 3.0 + 500.0


def test_wheel_loads_from_control_vector_match(plant: PlantParams, control: ControlParams) -> None:
    """The controller's own load matrix (C.LOAD_INV) solves the same equations."""
    from wmds_service.control.layout import C
    from wmds_service.control.params import build_control_vector

    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    np.testing.assert_allclose(c[C.WHEEL_X:C.WHEEL_X + 3], WX, atol=1e-12)
    np.testing.assert_allclose(c[C.WHEEL_Y:C.WHEEL_Y + 3], WY, atol=1e-12)
    out = np.empty(3)
    wheel_loads(2.5, -3.0, c[C.MASS], c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], out)
    np.testing.assert_allclose(out, _newton_loads_numpy(2.5, -3.0), rtol=1e-12)


# --------------------------------------------------------------------------- allocation
@pytest.mark.parametrize(("n", "seed", "yaw_ratio", "label"), [
    (2000, 1, (0.0, 0.1), "|mz| <= 0.1 |F| R"), (1000, 2, (0.1, 1.5), "yaw-dominated")])
def test_allocation_residual(n: int, seed: int, yaw_ratio: tuple[float, float],
                             label: str) -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(n, seed=seed, yaw_ratio=yaw_ratio):
        _, f = _allocate(fx, fy, mz, fz)
        worst = max(worst, float(np.abs(_residual(f, fx, fy, mz)).max()))
    print(f"allocation residual, {label}: max {worst:.2e} N (N m)")
    assert worst < 1e-9


def test_allocation_equal_utilisation_translation_and_small_yaw() -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in (*_random_demands(500, seed=3, yaw_ratio=(0.0, 0.0)),
                                 *_random_demands(500, seed=4, yaw_ratio=(0.0, 0.005))):
        util, f = _allocate(fx, fy, mz, fz)
        u = _utilisation(f, fz)
        worst = max(worst, float(np.ptp(u) / u.max()))
        assert util == pytest.approx(u.max(), rel=1e-12)
    print(f"equal utilisation (|mz| <= 0.005 |F| R): max spread {worst:.2e}")
    assert worst < 1e-6


def test_allocation_equal_utilisation_moderate_yaw(control: ControlParams) -> None:
    """|mz| = 1-5 % of |F| R_c: wherever equal utilisation is reachable, it is reached."""
    iterations = control.mc.allocation_iterations
    spread = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(500, seed=5, yaw_ratio=(0.01, 0.05)):
        _, f_conv = _allocate(fx, fy, mz, fz, iterations=1000)
        u_conv = _utilisation(f_conv, fz)
        if np.ptp(u_conv) / u_conv.max() > 1e-9:
            continue  # equal utilisation is not the min-max for this demand
        _, f = _allocate(fx, fy, mz, fz, iterations=iterations)
        u = _utilisation(f, fz)
        spread = max(spread, float(np.ptp(u) / u.max()))
    print(f"equal utilisation (|mz| = 1-5 % |F| R, {iterations} iterations): spread {spread:.2e}")
    assert spread < 1e-6


def test_allocation_warm_start_matches_cold_start() -> None:
    """The closed loop warm-starts the reweighting from the previous step: same answer."""
    worst = 0.0
    demands = _random_demands(200, seed=7, yaw_ratio=(0.0, 0.05))
    weights = np.zeros(3)
    for _, _, fx, fy, mz, fz in demands:
        f_warm = np.empty(6)
        distribute_forces(fx, fy, mz, fz, WX, WY, 30, NO_CAP, f_warm, weights,
                          np.empty(DISTRIBUTE_WORK))
        _, f_cold = _allocate(fx, fy, mz, fz)
        worst = max(worst, float(np.abs(f_warm.reshape(3, 2) - f_cold).max()))
    print(f"allocation warm vs cold start: max |dF| {worst:.2e} N")
    assert worst < 1e-6


def test_allocation_minmax_matches_slsqp_where_equal_is_not_optimal() -> None:
    fz = np.array([3923.0, 3811.0, 4035.0])
    fx, fy, mz = 0.0, 588.0, -616.0
    util, f = _allocate(fx, fy, mz, fz)
    u = _utilisation(f, fz)
    ref = _minmax_slsqp(fx, fy, mz, fz)
    print(f"min-max: allocation {util:.10f}, SLSQP {ref:.10f} (rel {util / ref - 1:+.2e}); "
          f"utilisations {u}")
    assert np.abs(_residual(f, fx, fy, mz)).max() < 1e-6
    # wheel 0 sits near the instantaneous centre: it stays below the others
    assert u[0] < 0.5 * u.max()
    assert util == pytest.approx(ref, rel=1e-6)


def test_allocation_minmax_not_above_slsqp_on_random_demands() -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(60, seed=6, yaw_ratio=(0.1, 0.4)):
        util, _ = _allocate(fx, fy, mz, fz)
        worst = max(worst, util / _minmax_slsqp(fx, fy, mz, fz) - 1.0)
    print(f"min-max vs SLSQP on random yaw-dominated demands: worst excess {worst:.2e}")
    assert worst < 1e-6


def test_allocation_friction_cap_scales_all_wheels() -> None:
    fz = _newton_loads_numpy(0.0, 5.0)
    util, f = _allocate(0.0, MASS_KG * 5.0, 0.0, fz, mu=0.3)
    assert util == pytest.approx(5.0 / G, rel=1e-9)  # demanded, before the cap
    np.testing.assert_allclose(_utilisation(f, fz), 0.3, rtol=1e-9)
    zero_util, zero_f = _allocate(0.0, 0.0, 0.0, fz)
    assert zero_util == 0.0 and np.all(zero_f == 0.0)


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
    delta, torque, alpha = wheel_command(c, load_plant_tire(plant).as_array(), vx, vy, fx, fy,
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


# --------------------------------------------------------------------------- tilt
def _track(target: np.ndarray, rate_max: float, acc_max: float, dt: float) -> np.ndarray:
    theta, rate = 0.0, 0.0
    out = np.empty((len(target), 2))
    for k, tgt in enumerate(target):
        theta, rate = tilt_track(theta, rate, float(tgt), rate_max, acc_max, dt)
        out[k] = theta, rate
    return out


@pytest.mark.parametrize("shape", ["step", "sine"])
def test_tilt_rate_and_acceleration_limits(control: ControlParams, shape: str) -> None:
    dt = 0.001
    rate_max, acc_max = control.tilt.max_rate_rad_s, control.tilt.max_acc_rad_s2
    assert (rate_max, acc_max) == (0.1, 0.1)  # paper §3.1 perception thresholds
    t = np.arange(12_000) * dt
    if shape == "step":
        target = np.where(t >= 0.5, 0.2, 0.0)
    else:
        target = 0.15 * np.sin(2.0 * math.pi * 0.4 * t)
    out = _track(target, rate_max, acc_max, dt)
    theta, rate = out[:, 0], out[:, 1]
    drate = np.abs(np.diff(np.r_[0.0, rate]))
    print(f"tilt {shape}: max rate {np.abs(rate).max():.6f}, max rate change per step "
          f"{drate.max():.3e} (limit {acc_max * dt:.1e})")
    assert np.abs(rate).max() <= rate_max + 1e-12
    assert drate.max() <= acc_max * dt + 1e-12
    np.testing.assert_allclose(np.diff(np.r_[0.0, theta]), rate * dt, atol=1e-15)
    if shape == "step":
        # time-optimal under the limits: 1 s up to 0.1 rad/s, 1 s down, ~1 s cruise -> ~3.5 s
        k = int(np.flatnonzero(np.abs(theta - 0.2) >= 1e-9)[-1]) + 1
        print(f"tilt step: settled (1e-9) at {k * dt:.3f} s, overshoot {theta.max() - 0.2:.2e}")
        assert 3.0 < k * dt < 4.5
        # discrete-time braking overshoots by ~5e-5 rad (0.003 deg) before settling
        assert theta.max() <= 0.2 + 1e-4, "overshoot"
        assert np.all(np.abs(theta[k:] - 0.2) < 1e-9)


def test_tilt_limits_hold_in_closed_loop(plant: PlantParams) -> None:
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    ref = _pulse_reference(duration_s=12.0)
    # float64 record: the rate limit holds exactly; a float32 record's rounding (1e-8 rad)
    # divided by dt would hide it
    result = simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float64)
    dt = plant.solver.dt_s
    for idx in (D.TILT_X, D.TILT_Y):
        tilt = np.r_[0.0, result.diagnostics[:, idx]]
        rate = np.diff(tilt) / dt
        assert np.abs(rate).max() <= 0.1 + 1e-9
        assert np.abs(np.diff(np.r_[0.0, rate])).max() <= 0.1 * dt + 1e-9
    assert result.diagnostics[:, D.TILT_X].max() > 0.05, "sustained ax should tilt the cabin"


# --------------------------------------------------------------------------- washout
def _pulse_reference(duration_s: float) -> ReferenceMotion:
    """Straight line: 2 m/s^2 for 3 s (raised-cosine edges of 0.2 s), then zero."""
    return build_reference(
        name="ax-pulse", description="2 m/s^2 for 3 s, then coast", dt_s=0.001,
        duration_s=duration_s, v0_m_s=0.0, accel_knots=[(0.5, 0.2, 2.0), (3.5, 0.2, -2.0)],
        curvature=lambda s: (np.zeros_like(s), np.zeros_like(s)),
    )


@pytest.mark.parametrize(
    ("setup", "overrides"),
    [("dynCLC", {}), ("kinCLC", {}), ("kinOLC", {"mc.low_speed_m_s": 0.3})],
)
def test_washout_returns_base_toward_origin(
    plant: PlantParams, setup: str, overrides: dict[str, float]
) -> None:
    # kinOLC only with its lead (and heading hold) kept down to the crawl band: see
    # test_kinematic_open_loop_washout_limit_is_the_faded_lead for the default
    control = load_control_params(
        overrides={"washout.enabled": 1, "tilt.enabled": 0, **overrides})
    ref = _pulse_reference(duration_s=30.0)
    result = simulate(ref, SETUPS[setup], plant, control)
    assert np.all(np.isfinite(result.states))
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    steer = np.abs(result.inputs[:, U.STEER_ANGLE:U.STEER_ANGLE + 3]).max()
    print(f"washout {setup}: peak distance {dist.max():.3f} m at {np.argmax(dist) * 1e-3:.2f} s, "
          f"final {dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), max |steer demand| "
          f"{steer:.2f} rad")
    # no wind-up of the infinitely steerable wheels: less than one full turn from the start
    assert steer < 2.0 * math.pi
    # without washout the same pulse leaves the base at 6 m/s, >150 m away after 30 s
    assert dist.max() > 5.0
    assert dist[-1] < 0.2 * dist.max()


@pytest.mark.parametrize("spin_damping", [0.0, 2500.0])
def test_kinematic_open_loop_washout_limit_is_the_faded_lead(plant: PlantParams,
                                                             spin_damping: float) -> None:
    # The kinematic MC has lateral and yaw authority only through its prediction lead (at
    # speed, a wheel steered along its velocity gives no slip force). By default the lead and
    # the heading hold fade out below mc.low_speed_m_s = 2 m/s, so an open-loop base crawling
    # back under washout (<= 1 m/s) has neither: its yaw wanders, the wheels chase the
    # yaw-rate part of their velocity and wind up. With the lead kept down to the crawl band
    # the base returns (lead only: 0.9 %; with mc.low_speed_m_s = 0.3, lead and heading hold:
    # the test above), but kinOLC is then worse on every urban scenario measured (score +12
    # to +54 %, README), so the default stays. The wheel-spin damping (issue #11, default
    # 2500 N s/m) takes the 25 Hz spin ringing out of the crawl and most of the wander with it.
    control = load_control_params(overrides={"washout.enabled": 1, "tilt.enabled": 0,
                                             "mc.spin_damping_n_s_m": spin_damping})
    result = simulate(_pulse_reference(duration_s=30.0), SETUPS["kinOLC"], plant, control)
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    steer = np.abs(result.inputs[:, U.STEER_ANGLE:U.STEER_ANGLE + 3]).max()
    psi = np.abs(result.states[:, X.PSI]).max()
    print(f"washout kinOLC (lead faded below 2 m/s, spin damping {spin_damping}): peak "
          f"{dist.max():.3f} m, final {dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), max "
          f"|steer demand| {steer:.2f} rad, max |yaw| {psi:.3f} rad")
    assert dist.max() > 5.0
    assert psi > 0.3  # the heading is not held at a crawl either way (reference yaw 0)
    if spin_damping == 0.0:
        # measured: final 6.0 m of the 12.1 m peak (50 %), yaw up to 0.72 rad, steer demand
        # up to 15.2 rad (more than two full turns)
        assert dist[-1] > 0.3 * dist.max()
        assert steer > 4.0 * math.pi
    else:
        # measured: final 1.9 m of the 12.0 m peak (16 %), yaw up to 0.59 rad, steer demand
        # up to 6.9 rad (still more than a turn: the lead is what is missing)
        assert dist[-1] < 0.25 * dist.max()
        assert 2.0 * math.pi < steer < 4.0 * math.pi


@pytest.mark.parametrize("offsets", ["tire", "removed"])
def test_open_loop_washout_limit_is_the_tire_offset(
    plant: PlantParams, monkeypatch: pytest.MonkeyPatch, offsets: str
) -> None:
    # dynOLC cannot wash the base out sideways: the MF 5.2 tire gives a lateral force at zero
    # slip (ply steer + conicity, PHY1/2, PVY1/2 of the .tir), 47 N per wheel at the static
    # load, 0.12 m/s^2 on the base: as large as the lateral washout demand while the base
    # crawls back (0.12-0.15 m/s^2). The paper's dynamic MC (eq. 2, c_alpha * alpha through
    # the origin) does not know it and open loop nothing corrects it. With the offsets removed
    # from the plant tire the same run returns.
    if offsets == "removed":
        def no_offsets(params: PlantParams) -> TireParameters:
            return dataclasses.replace(load_plant_tire(params), PHY1=0.0, PHY2=0.0, PVY1=0.0,
                                       PVY2=0.0)
        for module in (plant_model, simulation_module, control_params_module):
            monkeypatch.setattr(module, "load_plant_tire", no_offsets)
    tire = simulation_module.load_plant_tire(plant).as_array()
    fz = MASS_KG * G / 3.0
    fy0 = mf52_forces(tire, fz, 0.0, 0.0, 0.0, 1.0)[1]
    print(f"tire offsets {offsets}: Fy(alpha = 0) {fy0:.1f} N per wheel, "
          f"{3.0 * fy0 / MASS_KG:.3f} m/s^2 on the base")
    control = load_control_params(overrides={"washout.enabled": 1, "tilt.enabled": 0})
    result = simulate(_pulse_reference(duration_s=30.0), SETUPS["dynOLC"], plant, control)
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    print(f"washout dynOLC, tire offsets {offsets}: peak {dist.max():.3f} m, final "
          f"{dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), final y "
          f"{result.states[-1, X.POS_Y]:.3f} m")
    assert dist.max() > 5.0
    if offsets == "tire":
        assert 0.1 < 3.0 * abs(fy0) / MASS_KG < 0.15
        # measured: final 3.2 m of the 12.1 m peak (27 %), 2.9 m of it sideways
        assert dist[-1] > 0.2 * dist.max()
        assert abs(result.states[-1, X.POS_Y]) > 0.8 * dist[-1]
    else:
        assert fy0 == 0.0
        # measured: 0.01 m (0.1 %)
        assert dist[-1] < 0.02 * dist.max()


# --------------------------------------------------------------------------- paper maneuvers
def _paper_control() -> ControlParams:
    return load_control_params(overrides={"tilt.enabled": 0, "washout.enabled": 0})


@pytest.mark.parametrize("setup", ["kinOLC", "dynOLC", "kinCLC", "dynCLC"])
def test_tjunction_runs_through_standstill(plant: PlantParams, setup: str) -> None:
    ref = build_paper_reference("tjunction", plant.solver.dt_s)
    result = simulate(ref, SETUPS[setup], plant, _paper_control())
    for arr in (result.states, result.outputs, result.inputs, result.diagnostics):
        assert np.all(np.isfinite(arr))
    speed = np.hypot(result.states[:, X.VEL_X], result.states[:, X.VEL_Y])
    stop = np.flatnonzero(ref.speed_m_s[: len(speed)] == 0.0)
    assert stop.size > 1000, "the reference has a stop"
    # the base passes through standstill within 1 s of the reference's stop
    window = speed[stop[0] - 1000:stop[-1] + 1000]
    print(f"T-junction {setup}: min speed around the stop {window.min():.2e} m/s, "
          f"max speed {speed.max():.2f} m/s")
    assert speed.max() < 7.0
    assert window.min() < 0.05


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e * e)))


def _errors(result: SimulationResult) -> tuple[float, float]:
    ref = result.reference
    n = result.n_steps
    _, ay, yaw_acc = result.perceived()
    return _rms(ref.ay_m_s2[:n] - ay), _rms(ref.yaw_acc_rad_s2[:n] - yaw_acc)


@pytest.mark.parametrize("mc", ["dyn", "kin"])
def test_closed_loop_beats_open_loop_on_horizontal8(plant: PlantParams, mc: str) -> None:
    ref = build_paper_reference("horizontal8", plant.solver.dt_s)
    control = _paper_control()
    olc = _errors(simulate(ref, SETUPS[f"{mc}OLC"], plant, control))
    clc = _errors(simulate(ref, SETUPS[f"{mc}CLC"], plant, control))
    print(f"horizontal-8 RMS errors (ay m/s^2, yaw acc rad/s^2): {mc}OLC {olc[0]:.4f} "
          f"{olc[1]:.4f}, {mc}CLC {clc[0]:.4f} {clc[1]:.4f}")
    assert clc[0] < olc[0]
    assert clc[1] < olc[1]


# --------------------------------------------------------------------------- plain vs compiled
_LOOP_SCRIPT = """
import sys
import numpy as np
from plant import _jit
from plant.params import load_plant_params
from wmds_service.control.params import SETUPS, load_control_params
from wmds_service.scenarios.paper import build_paper_reference
from wmds_service.simulation import simulate
plant = load_plant_params()
control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
control_mf = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                           "mc.slip_model": 1})
ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(0.3)
arrays = {}
control_obs = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                            "mc.state_source": 2})
noisy = load_plant_params(overrides={"sensors.imu_accel_noise_std_m_s2": 0.05,
                                     "sensors.imu_gyro_bias_rad_s": 0.001,
                                     "sensors.encoder_noise_std_rad_s": 0.1})
runs = [(name, setup, control, plant) for name, setup in SETUPS.items()]
runs += [("dynOLC+mf", SETUPS["dynOLC"], control_mf, plant),
         ("dynCLC+mf", SETUPS["dynCLC"], control_mf, plant),
         ("dynCLC+observer", SETUPS["dynCLC"], control_obs, noisy)]
for name, setup, ctl, pl in runs:
    r = simulate(ref, setup, pl, ctl, start_moving=True, record_dtype=np.float64)
    for field in ("states", "outputs", "inputs", "diagnostics"):
        arrays[f"{name}.{field}"] = getattr(r, field)
np.savez(sys.argv[1], **arrays)
print(_jit.JIT_ENABLED)
"""


def test_plain_and_compiled_loop_agree(tmp_path: Path) -> None:
    env = dict(os.environ)
    env["WMDS_NO_JIT"] = "1" if _jit.JIT_ENABLED else "0"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    out = tmp_path / "loop.npz"
    proc = subprocess.run(
        [sys.executable, "-c", _LOOP_SCRIPT, str(out)], cwd=REPO, env=env,
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == str(not _jit.JIT_ENABLED)
    theirs = np.load(out)
    plant = load_plant_params()
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    control_mf = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                               "mc.slip_model": 1})
    ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(0.3)
    worst = 0.0
    control_obs = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                                "mc.state_source": 2})
    noisy = load_plant_params(overrides={"sensors.imu_accel_noise_std_m_s2": 0.05,
                                         "sensors.imu_gyro_bias_rad_s": 0.001,
                                         "sensors.encoder_noise_std_rad_s": 0.1})
    runs = [(name, setup, control, plant) for name, setup in SETUPS.items()]
    runs += [("dynOLC+mf", SETUPS["dynOLC"], control_mf, plant),
             ("dynCLC+mf", SETUPS["dynCLC"], control_mf, plant),
             ("dynCLC+observer", SETUPS["dynCLC"], control_obs, noisy)]
    for name, setup, ctl, pl in runs:
        r = simulate(ref, setup, pl, ctl, start_moving=True, record_dtype=np.float64)
        assert np.abs(r.diagnostics[:, D.TILT_Y]).max() > 0.0, "tilt not exercised"
        for field in ("states", "outputs", "inputs", "diagnostics"):
            mine = getattr(r, field)
            other = theirs[f"{name}.{field}"]
            assert mine.shape == other.shape and np.all(np.isfinite(mine))
            worst = max(worst, float((np.abs(mine - other) / (1.0 + np.abs(other))).max()))
            np.testing.assert_allclose(mine, other, rtol=1e-9, atol=1e-9,
                                       err_msg=f"{name}.{field}")
    print(f"closed loop plain vs compiled (0.3 s horizontal-8, 4 setups, 2 with the MF slip "
          "model, 1 with the observer on noisy sensors): max rel diff "
          f"{worst:.2e}")


def test_record_precision_does_not_change_the_run(plant: PlantParams) -> None:
    """The loop runs in float64 on its own arrays: a float32 record is the float64 record
    rounded, value for value, and the default record is float32."""
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(2.0)
    r64 = simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float64)
    r32 = simulate(ref, SETUPS["dynCLC"], plant, control)
    for field in ("states", "outputs", "inputs", "diagnostics"):
        a32, a64 = getattr(r32, field), getattr(r64, field)
        assert a32.dtype == np.float32 and a64.dtype == np.float64, field
        np.testing.assert_array_equal(a32, a64.astype(np.float32), err_msg=field)
    with pytest.raises(ValueError, match="record_dtype"):
        simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float16)
