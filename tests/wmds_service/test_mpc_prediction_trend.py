"""MPC without preview: the live prediction with the onset in progress carried
(``mca.prediction_trend_s``, ``mca.prediction_decay_s``; :meth:`CueingMpc._prediction`)."""

from __future__ import annotations

import numpy as np
import pytest

from plant.params import ParameterError, load_plant_params
from wmds_service.control.mpc import CueingMpc, vehicle_specific_force
from wmds_service.control.params import load_control_params
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s


def reference(ax: np.ndarray, ay: np.ndarray) -> ReferenceMotion:
    n = ax.shape[0]
    t = np.arange(n) * DT
    speed = 5.0 + np.cumsum(ax) * DT
    z = np.zeros(n)
    return ReferenceMotion(name="synthetic", source="test", description="", dt_s=DT, t_s=t,
                           x_m=np.cumsum(speed) * DT, y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=speed, ax_m_s2=ax, ay_m_s2=ay, yaw_rate_rad_s=z.copy(),
                           yaw_acc_rad_s2=z.copy())


def mpc_for(ref: ReferenceMotion, **mca: float | str) -> CueingMpc:
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": "false",
                                       **{f"mca.{k}": v for k, v in mca.items()}})
    return CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)


def stage_mid_times(mpc: CueingMpc) -> np.ndarray:
    return (mpc.offsets[:-1] + 0.5 * mpc.steps) * DT


def test_defaults_carry_the_trend_and_decay_slower() -> None:
    """The session-7 defaults (measured: benchmarks/results/mpc_nopreview_trend.md)."""
    m = load_control_params().mca
    assert m.prediction_trend_s == 0.5
    assert m.prediction_decay_s == 1.5


@pytest.mark.parametrize("trend", [0.5, 1.0])
def test_a_ramp_is_carried_for_the_trend_time_then_decays(trend: float) -> None:
    """The vehicle's ax ramps at 2 m/s^3 from 1 s on; at 1.5 s (0.5 s into the ramp, 1 m/s^2)
    the prediction per stage is (f0 + J tr (1 - exp(-t/tr))) exp(-t/decay): above the current
    force on the near stages (the onset goes on), bounded by f0 + J tr, and the lateral axis
    (constant 0.3 m/s^2, rate 0) is the plain decay."""
    n = int(3.0 / DT) + 1
    t_ref = np.arange(n) * DT
    jerk = 2.0
    ax = np.where(t_ref >= 1.0, jerk * (t_ref - 1.0), 0.0)
    ref = reference(ax, np.full(n, 0.3))
    mpc = mpc_for(ref, prediction_trend_s=trend, prediction_decay_s=1.5)
    k0 = int(round(1.5 / DT))
    f, _ = mpc._prediction(k0, 0.0)
    t = stage_mid_times(mpc)
    decay = np.exp(-t / 1.5)
    f0 = ax[k0]
    expected = (f0 + jerk * trend * (1.0 - np.exp(-t / trend))) * decay
    assert f[:, 0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert f[0, 0] > f0 * decay[0]  # the onset in progress goes on
    assert np.all(f[:, 0] <= f0 + jerk * trend)
    assert f[:, 1] == pytest.approx(0.3 * decay, rel=1e-12)


def test_trend_off_or_a_steady_force_is_the_plain_decay() -> None:
    """prediction_trend_s = 0 gives the current force decaying (the prediction before
    session 7, bit for bit); a force that does not change has no trend to carry, and the
    first solve (no past) carries none either."""
    n = int(3.0 / DT) + 1
    t_ref = np.arange(n) * DT
    ramp = np.where(t_ref >= 1.0, 2.0 * (t_ref - 1.0), 0.0)
    k0 = int(round(1.5 / DT))
    off = mpc_for(reference(ramp, np.zeros(n)), prediction_trend_s=0.0, prediction_decay_s=1.0)
    f, _ = off._prediction(k0, 0.0)
    t = stage_mid_times(off)
    assert np.array_equal(f[:, 0], off.f_veh[k0][0] * np.exp(-t / 1.0))
    steady = mpc_for(reference(np.full(n, 0.8), np.full(n, -0.2)), prediction_trend_s=0.5)
    f, _ = steady._prediction(k0, 0.0)
    decay = np.exp(-stage_mid_times(steady) / steady.control.mca.prediction_decay_s)
    assert np.array_equal(f, steady.f_veh[k0][None, :] * decay[:, None])
    first = mpc_for(reference(ramp, np.zeros(n)), prediction_trend_s=0.5)
    f, _ = first._prediction(0, 0.0)
    assert np.array_equal(f, first.f_veh[0][None, :] * decay[:, None])


def test_negative_trend_is_rejected() -> None:
    with pytest.raises(ParameterError) as exc:
        load_control_params(overrides={"mca.prediction_trend_s": -0.1})
    assert "prediction_trend_s" in str(exc.value)
