"""The dynamic MC's MF slip model (mc.slip_model = 1): slips from the MF 5.2 tire itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.params import ParameterError, load_plant_params
from plant.plant_tire import load_plant_tire
from plant.tire import cornering_stiffness, steady_state_forces
from wmds_service.control.motion_control import solve_slip_angle, solve_slips_mf, wheel_command
from wmds_service.control.params import get_setup, load_control_params
from wmds_service.runner import prepare_job, run_job

FZ_N = 3922.66  # static wheel load (1200 kg g / 3)
SPEED_M_S = 10.0


@pytest.fixture(scope="module")
def tire():
    return load_plant_tire(load_plant_params())


def _forces_at(tire, kappa: float, alpha: float) -> tuple[float, float]:
    """Force along and to the left of a wheel turned ``alpha`` from its velocity, from the
    vectorised MF evaluation (its slip angle is -tan(alpha), see _mf_wheel_forces)."""
    fx, fy, _ = steady_state_forces(tire, FZ_N, kappa, -math.tan(alpha), 0.0,
                                    SPEED_M_S * math.cos(alpha))
    return float(fx), float(fy)


def _solve(tire, f_mag: float, phi: float) -> tuple[float, float, bool]:
    return solve_slips_mf(tire.as_array(), FZ_N, f_mag, phi, SPEED_M_S, 0.0, 0.0)


@pytest.mark.parametrize(("f_mag", "phi"), [
    (300.0, 0.5 * math.pi), (1500.0, 0.5 * math.pi), (2500.0, -0.5 * math.pi),
    (2000.0, 1.0), (2800.0, 2.2), (1200.0, -0.3), (3000.0, 0.5 * math.pi)])
def test_mf_slips_give_the_demanded_force(tire, f_mag: float, phi: float) -> None:
    """The returned (kappa, alpha) reproduce the demand through the MF itself: |F| cos and
    sin of (phi - alpha) along and across the turned wheel."""
    alpha, kappa, ok = _solve(tire, f_mag, phi)
    assert ok
    fx, fy = _forces_at(tire, kappa, alpha)
    assert fx == pytest.approx(f_mag * math.cos(phi - alpha), abs=2e-3)
    assert fy == pytest.approx(f_mag * math.sin(phi - alpha), abs=2e-3)


def test_mf_slip_angle_grows_faster_than_linear_toward_saturation(tire) -> None:
    """The odd part of the MF slip angle (the file's ply steer, conicity and SVy shift the
    even part) is the linear eq. (4) with the tire's own cornering stiffness (4.E25) for
    small demands, and grows ever faster than linear as the tire saturates."""
    c_alpha = float(cornering_stiffness(tire, FZ_N))
    ratios = []
    for f in (100.0, 1200.0, 2000.0, 2800.0, 3200.0):
        left, _, ok_l = _solve(tire, f, 0.5 * math.pi)
        right, _, ok_r = _solve(tire, f, -0.5 * math.pi)
        assert ok_l and ok_r
        linear = solve_slip_angle(c_alpha, f, 0.5 * math.pi, 1.0, 1e-12, 0, 1e-3)
        ratios.append(0.5 * (left - right) / linear)
    print(f"MF / linear slip angle (odd part) at 0.1..3.2 kN lateral: {np.round(ratios, 4)}")
    assert ratios[0] == pytest.approx(1.0, abs=0.005)
    assert all(b > a for a, b in zip(ratios, ratios[1:], strict=False))
    assert ratios[-1] > 1.2


def test_longitudinal_force_needs_more_slip_angle(tire) -> None:
    """Combined slip: the same 2 kN lateral to the wheel's path takes more slip angle while
    the tire also drives hard (less lateral capacity is left), hardly more under light
    drive."""
    f_lat = 2000.0
    alpha_pure, _, _ = _solve(tire, f_lat, 0.5 * math.pi)
    ratio = {}
    for f_long in (1000.0, 3000.0):
        alpha, kappa, ok = _solve(tire, math.hypot(f_long, f_lat), math.atan2(f_lat, f_long))
        assert ok and kappa > 0.0
        fx, fy = _forces_at(tire, kappa, alpha)  # wheel frame: back to the velocity frame
        ca, sa = math.cos(alpha), math.sin(alpha)
        assert ca * fx - sa * fy == pytest.approx(f_long, abs=5e-3)
        assert sa * fx + ca * fy == pytest.approx(f_lat, abs=5e-3)
        ratio[f_long] = alpha / alpha_pure
    print(f"slip angle for 2 kN lateral, relative to pure slip: {ratio}")
    assert ratio[1000.0] == pytest.approx(1.0, abs=0.01)
    assert ratio[3000.0] > 1.1


def test_demand_beyond_the_tire_falls_back_to_the_linear_model(tire) -> None:
    f = 1.5 * FZ_N  # above the friction peak of this tire
    _, _, ok = _solve(tire, f, 0.5 * math.pi)
    assert not ok
    from wmds_service.control.layout import WS, C, SlipModel
    from wmds_service.control.params import SETUPS, build_control_vector

    c = build_control_vector(load_control_params(), load_plant_params(), SETUPS["dynOLC"],
                             full_scale=False)
    out = {}
    for model in (SlipModel.LINEAR, SlipModel.MAGIC_FORMULA):
        c[C.SLIP_MODEL] = model
        ws = np.zeros(WS.N)
        ws_new = ws.copy()
        cmd = wheel_command(c, tire.as_array(), 10.0, 0.0, 0.0, f, FZ_N, ws, ws_new)
        out[model] = (cmd, ws_new[WS.KAPPA_PREV])
    assert out[SlipModel.MAGIC_FORMULA] == out[SlipModel.LINEAR]
    assert out[SlipModel.MAGIC_FORMULA][1] == 0.0


def test_slip_model_must_be_0_or_1() -> None:
    with pytest.raises(ParameterError, match="mc.slip_model"):
        load_control_params(overrides={"mc.slip_model": 2})


def test_mf_slip_model_cuts_the_open_loop_error_on_horizontal8() -> None:
    """dynOLC on the 12.2 m/s figure eight: the MF slip model takes the tire's saturation
    into the steer command, which the linear eq. (4) cannot."""
    rms = {}
    for model in (0, 1):
        job = prepare_job("horizontal8", "dynOLC", None, {"mc.slip_model": model})
        assert get_setup("dynOLC").dynamic_mc
        _, metrics = run_job(job)
        rms[model] = (metrics["errors"]["ay"]["rms"], metrics["errors"]["ax"]["rms"])
    print(f"dynOLC horizontal8 RMS (ay, ax) m/s^2: linear {rms[0]}, MF {rms[1]}")
    assert rms[1][0] < 0.7 * rms[0][0]
    assert rms[1][1] < 0.7 * rms[0][1]
