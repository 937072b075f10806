"""Sensors: seeded noise and bias on the IMU and encoders; the IMU-integrated state."""

from __future__ import annotations

import numpy as np
import pytest

from plant.layout import X, Y
from plant.params import load_plant_params
from wmds_service.control.params import get_setup, load_control_params
from wmds_service.scenarios.paper import build_paper_reference
from wmds_service.simulation import simulate

NOISY = {"sensors.imu_accel_noise_std_m_s2": 0.05, "sensors.imu_accel_bias_x_m_s2": 0.02,
         "sensors.imu_accel_bias_y_m_s2": -0.03, "sensors.imu_gyro_noise_std_rad_s": 0.002,
         "sensors.imu_gyro_bias_rad_s": 0.001, "sensors.encoder_noise_std_rad_s": 0.1}


def _run(overrides: dict, duration_s: float = 10.0, state_source: int = 0):
    plant = load_plant_params(overrides=overrides)
    control = load_control_params(overrides={"tilt.enabled": 0, "washout.enabled": 0,
                                             "mc.state_source": state_source})
    ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(duration_s)
    return simulate(ref, get_setup("dynOLC"), plant, control)


def test_noise_statistics_and_bias() -> None:
    r = _run({**NOISY, "sensors.seed": 7})
    ex = r.outputs[:, Y.IMU_AX] - r.outputs[:, Y.AX_TRUE]
    ey = r.outputs[:, Y.IMU_AY] - r.outputs[:, Y.AY_TRUE]
    er = r.outputs[:, Y.IMU_YAW_RATE] - r.states[:-1, X.YAW_RATE]
    ew = r.outputs[:, Y.WHEEL_SPEED:Y.WHEEL_SPEED + 3] - r.states[:-1, X.OMEGA:X.OMEGA + 3]
    n = ex.shape[0]
    # mean within 4 standard errors, std within 3 %
    assert ex.mean() == pytest.approx(0.02, abs=4 * 0.05 / np.sqrt(n))
    assert ey.mean() == pytest.approx(-0.03, abs=4 * 0.05 / np.sqrt(n))
    assert er.mean() == pytest.approx(0.001, abs=4 * 0.002 / np.sqrt(n))
    assert ex.std() == pytest.approx(0.05, rel=0.03)
    assert er.std() == pytest.approx(0.002, rel=0.03)
    assert ew.std() == pytest.approx(0.1, rel=0.03)
    assert abs(np.corrcoef(ex, ey)[0, 1]) < 0.05  # independent channels


def test_noise_is_seeded() -> None:
    a = _run({**NOISY, "sensors.seed": 3}, duration_s=2.0)
    b = _run({**NOISY, "sensors.seed": 3}, duration_s=2.0)
    c = _run({**NOISY, "sensors.seed": 4}, duration_s=2.0)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.outputs[:, Y.IMU_AX], c.outputs[:, Y.IMU_AX])


def test_exact_sensors_calculated_state_matches_ideal() -> None:
    """With exact sensors the IMU-integrated state (the paper's 'calculated' DS states) is
    the plant's state to round-off: same integration scheme as the plant."""
    calc = _run({}, duration_s=10.0, state_source=0)
    ideal = _run({}, duration_s=10.0, state_source=1)
    np.testing.assert_allclose(calc.states[:, X.POS_X], ideal.states[:, X.POS_X], atol=1e-6)
    np.testing.assert_allclose(calc.states[:, X.POS_Y], ideal.states[:, X.POS_Y], atol=1e-6)
    np.testing.assert_allclose(calc.states[:, X.PSI], ideal.states[:, X.PSI], atol=1e-9)


def test_gyro_bias_makes_calculated_heading_drift() -> None:
    """A gyro bias integrates into the calculated yaw: the drift mechanism the paper
    suspects (§4.2). The ideal state source does not see it."""
    bias = {"sensors.imu_gyro_bias_rad_s": 0.005}
    calc = _run(bias, duration_s=10.0, state_source=0)
    ideal = _run(bias, duration_s=10.0, state_source=1)
    ref_yaw = calc.reference.yaw_rad[: calc.n_steps + 1]
    err_calc = np.abs(calc.states[:, X.PSI] - ref_yaw).max()
    err_ideal = np.abs(ideal.states[:, X.PSI] - ref_yaw).max()
    # the controller holds its biased estimate on the reference: the true heading is off by
    # about bias * t (0.05 rad after 10 s); with the ideal source the heading stays on
    assert err_calc > 0.03
    assert err_ideal < 0.5 * err_calc
