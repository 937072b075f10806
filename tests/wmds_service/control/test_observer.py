"""The state observer (mc.state_source = 2): a Kalman filter on the IMU and wheel encoders."""

from __future__ import annotations

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError
from wmds_service.control.layout import D
from wmds_service.control.params import load_control_params
from wmds_service.runner import prepare_job, run_job

# a consumer-grade IMU with biases, and noisy encoders (the plant's sensor model)
NOISY = {"sensors.imu_accel_noise_std_m_s2": 0.05, "sensors.imu_accel_bias_x_m_s2": 0.02,
         "sensors.imu_accel_bias_y_m_s2": -0.03, "sensors.imu_gyro_noise_std_rad_s": 0.002,
         "sensors.imu_gyro_bias_rad_s": 0.001, "sensors.encoder_noise_std_rad_s": 0.1}


def _run(source: int, sensors: dict) -> tuple[np.ndarray, np.ndarray, dict]:
    """horizontal8 x dynCLC, 60 s at full scale; |v_est - v| and |psi_est - psi| per step."""
    res, metrics = run_job(prepare_job("horizontal8", "dynCLC", None,
                                       {"mc.state_source": source, **sensors}))
    d = res.diagnostics.astype(np.float64)
    x = res.states[1:].astype(np.float64)
    dv = np.hypot(d[:, D.VX_EST] - x[:, X.VEL_X], d[:, D.VY_EST] - x[:, X.VEL_Y])
    dpsi = np.abs(d[:, D.PSI_EST] - x[:, X.PSI])
    return dv, dpsi, metrics


def test_observer_follows_the_true_state_with_exact_sensors() -> None:
    dv, dpsi, _ = _run(2, {})
    print(f"observer, exact sensors: max |dv| {dv.max():.4f} m/s, max |dpsi| {dpsi.max():.5f}")
    assert dv.max() < 0.05
    assert dpsi.max() < 0.01


def test_observer_bounds_the_velocity_error_of_a_biased_imu() -> None:
    """The integrated IMU's velocity error grows with the accelerometer bias; the observer's
    encoders bound it, and the base drifts less from the vehicle's path."""
    dv_calc, _, m_calc = _run(0, NOISY)
    dv_obs, _, m_obs = _run(2, NOISY)
    dev_calc = m_calc["tracking"]["path_deviation_max_m"]
    dev_obs = m_obs["tracking"]["path_deviation_max_m"]
    print(f"biased IMU: max |dv| calculated {dv_calc.max():.3f}, observer {dv_obs.max():.3f} "
          f"m/s; path deviation {dev_calc:.1f} vs {dev_obs:.1f} m; RMS ay "
          f"{m_calc['errors']['ay']['rms']:.3f} vs {m_obs['errors']['ay']['rms']:.3f}")
    # the calculated states drift (bias x time), the observer's error stays bounded
    assert dv_calc[-1] > 0.5 and dv_calc[-1] > 0.9 * dv_calc.max()
    assert dv_obs.max() < 0.6 * dv_calc.max()
    assert dev_obs < 0.7 * dev_calc
    assert m_obs["errors"]["ay"]["rms"] < m_calc["errors"]["ay"]["rms"]


@pytest.mark.parametrize(("key", "value"), [
    ("mc.state_source", 3), ("observer.imu_accel_std_m_s2", 0.0),
    ("observer.side_slip_measurement", 2), ("observer.odometry_std_m_s", 0.0)])
def test_observer_parameters_are_checked(key: str, value: float) -> None:
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        load_control_params(overrides={key: value})
