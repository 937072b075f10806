"""The base's tracking lag in the MPC's prediction (``mca.tracking_lag``, issue #15)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError, load_plant_params
from wmds_service.control.layout import CS
from wmds_service.control.mpc import (
    IA,
    IAA,
    NX,
    CueingMpc,
    tracking_lag_on,
    vehicle_specific_force,
)
from wmds_service.control.params import load_control_params
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s


def reference(ax: float, ay: float, seconds: float = 4.0) -> ReferenceMotion:
    n = int(seconds / DT) + 1
    t = np.arange(n) * DT
    speed = 5.0 + ax * t
    z = np.zeros(n)
    return ReferenceMotion(name="synthetic", source="test", description="", dt_s=DT, t_s=t,
                           x_m=np.cumsum(speed) * DT, y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=speed, ax_m_s2=np.full(n, ax), ay_m_s2=np.full(n, ay),
                           yaw_rate_rad_s=z.copy(), yaw_acc_rad_s2=z.copy())


def _mpc(lag: int, **mca: float) -> CueingMpc:
    ref = reference(-1.0, 0.5)
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.tracking_lag": lag,
                                       **{f"mca.{k}": v for k, v in mca.items()}})
    return CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)


def _lagged_ramp(ad0: np.ndarray, a: np.ndarray, j: np.ndarray, e: np.ndarray, tau: float,
                 h: float, n: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: the command a + j t, followed at once along e and through
    d a_d / dt = (a_cmd - a_d) / tau across it, integrated by RK4 in n steps; returns the
    delivered acceleration at h and its average over [0, h] (Simpson)."""
    pm = np.outer(e, e)
    qm = np.eye(2) - pm

    def cmd(t: float) -> np.ndarray:
        return a + j * t

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return qm @ (cmd(t) - y) / tau

    y = qm @ ad0
    dt = h / n
    vals = [y + pm @ cmd(0.0)]
    for i in range(n):
        t = i * dt
        k1 = rhs(t, y)
        k2 = rhs(t + dt / 2, y + dt / 2 * k1)
        k3 = rhs(t + dt / 2, y + dt / 2 * k2)
        k4 = rhs(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        vals.append(y + pm @ cmd(t + dt))
    arr = np.array(vals)  # Simpson's rule (n even)
    avg = (arr[0] + arr[-1] + 4 * arr[1:-1:2].sum(axis=0) + 2 * arr[2:-1:2].sum(axis=0)) / (3 * n)
    return arr[-1], avg


@pytest.mark.parametrize("tau", [0.0, 0.12, 0.5])
def test_lag_rows_are_the_exact_lagged_ramp(tau: float) -> None:
    """The delivered-acceleration dynamics rows and the otolith rows' acceleration part,
    with the per-solve entries set for a heading, a velocity direction and a lag, equal an
    RK4 integration of the lag on every stage (end value and stage average turned into the
    platform frame)."""
    mpc = _mpc(1)
    assert mpc.nx == NX + 2 + (2 if mpc.canal else 0)  # (+ the canal states, mca.canal_model)
    rng = np.random.default_rng(3)
    heading = rng.uniform(-1.0, 1.0, mpc.n)
    e = np.array([math.cos(0.7), math.sin(0.7)])
    a_mat = mpc.A.copy()
    a_mat.data[mpc.lag_idx] = mpc._lag_values(heading, e, tau)
    a_phys = a_mat @ np.diag(1.0 / mpc.dscale)  # columns back to physical units
    for k in range(mpc.n):
        h = float(mpc.hs[k])
        ad0, a, j = rng.normal(size=2), rng.normal(size=2), 3.0 * rng.normal(size=2)
        if tau > 0:
            end, avg = _lagged_ramp(ad0, a, j, e, tau, h)
        else:  # no lag: delivered = commanded
            end, avg = a + j * h, a + j * h / 2
        x = np.zeros(mpc.nz)
        x[mpc._xi(k, IAA):mpc._xi(k, IAA) + 2] = ad0
        x[mpc._xi(k, IA):mpc._xi(k, IA) + 2] = a
        x[mpc._ui(k, 0):mpc._ui(k, 0) + 2] = j
        x[mpc._xi(k + 1, IAA):mpc._xi(k + 1, IAA) + 2] = end
        r0 = mpc.rows_dyn + k * mpc.nx
        dyn = np.asarray(a_phys[r0 + 14:r0 + 16] @ x).ravel()
        assert np.max(np.abs(dyn)) < 1e-9
        # otolith rows: -bd_i times the platform-frame stage average (z and tilt zero)
        c, s = math.cos(heading[k]), math.sin(heading[k])
        avg_p = np.array([[c, s], [-s, c]]) @ avg
        bd = mpc.bd_st[k]
        oto = np.asarray(a_phys[mpc.oto_rows[k]] @ x).ravel()
        expect = -np.array([bd[0] * avg_p[0], bd[1] * avg_p[0], bd[0] * avg_p[1],
                            bd[1] * avg_p[1]])
        assert oto == pytest.approx(expect, rel=1e-8, abs=1e-12)


def test_lag_is_the_tires_build_up_faded_at_rest() -> None:
    """sigma_alpha / |v| across the velocity, capped at tracking_lag_max_s; below the
    standstill speed linear in the speed down to 0 at rest (no step at that speed)."""
    mpc = _mpc(1)
    sigma = mpc.sigma_m
    assert 0.2 < sigma < 0.5  # the plant tire's relaxation length at the static load [m]
    v_st = mpc.control.mc.standstill_speed_m_s
    e, tau = mpc.tracking_lag(0.0, -2.0)
    assert e == pytest.approx([0.0, -1.0]) and tau == pytest.approx(sigma / 2.0)
    assert mpc.tracking_lag(0.3, 0.4)[1] == pytest.approx(min(sigma / 0.5, 0.5))
    cap = min(sigma / v_st, 0.5)
    assert mpc.tracking_lag(0.5 * v_st, 0.0)[1] == pytest.approx(0.5 * cap)
    assert mpc.tracking_lag(v_st * (1 - 1e-9), 0.0)[1] == pytest.approx(
        mpc.tracking_lag(v_st, 0.0)[1], rel=1e-6)
    assert mpc.tracking_lag(0.0, 0.0)[1] == 0.0
    assert _mpc(1, tracking_lag_max_s=0.1).tracking_lag(0.0, -2.0)[1] == pytest.approx(0.1)


@pytest.mark.parametrize(("setting", "preview", "on"), [
    (None, "true", False), (None, "false", False), (0, "true", False), (1, "false", True),
    (2, "true", True), (2, "false", False)])
def test_the_setting_chooses_where_the_lag_is_modelled(setting: int | None, preview: str,
                                                  on: bool) -> None:
    over = {"mca.mode": "mpc", "mca.preview": preview}
    if setting is not None:
        over["mca.tracking_lag"] = setting
    c = load_control_params(overrides=over)
    ref = reference(-1.0, 0.0, 1.0)
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    assert tracking_lag_on(c.mca) is on and mpc.lag is on
    assert mpc.nx == (NX + 2 if on else NX) + (2 if mpc.canal else 0)


def test_without_lag_the_plan_is_the_one_without_the_states() -> None:
    """At rest the lag is 0, the delivered acceleration is the command, and the solved plan
    (command, tilt) is the plan of the QP without the two extra states."""
    plans = []
    for lag in (0, 1):
        mpc = _mpc(lag, eps=1e-7, max_iter=2000)
        mpc.fill(0, mpc.period, np.zeros(CS.N), np.zeros(X.N))
        assert mpc.stats.solved == 1 and mpc.plan is not None
        nodes = mpc.plan[:(mpc.n + 1) * mpc.nx].reshape(mpc.n + 1, mpc.nx)[:, :NX]
        plans.append(nodes)
    assert np.max(np.abs(plans[0][:, IA:IA + 4])) > 0.01  # the plan does something
    assert plans[1] == pytest.approx(plans[0], abs=1e-4)


def test_with_lag_the_start_is_the_measured_acceleration() -> None:
    """The delivered acceleration starts from the measurement (a_meas), the command from
    its own state, and across a 2 m/s motion the delivered one lags the command."""
    mpc = _mpc(1)
    mpc.a_meas[:] = (0.0, 0.3)
    cs = np.zeros(CS.N)
    xt = np.zeros(X.N)
    xt[X.VEL_X] = 2.0
    cs[CS.VX_EST] = 2.0
    mpc.fill(0, mpc.period, cs, xt)
    assert mpc.plan is not None
    nodes = mpc.plan[:(mpc.n + 1) * mpc.nx].reshape(mpc.n + 1, mpc.nx)
    assert nodes[0, IAA:IAA + 2] == pytest.approx([0.0, 0.3], abs=1e-6)
    assert nodes[0, IA:IA + 2] == pytest.approx([0.0, 0.0], abs=1e-6)
    # along x (the velocity) delivered = commanded at the nodes; across it, lagged
    assert nodes[1:, IAA] == pytest.approx(nodes[1:, IA], abs=1e-6)
    assert not np.allclose(nodes[1:, IAA + 1], nodes[1:, IA + 1], atol=1e-3)


@pytest.mark.parametrize(("key", "value"), [("mca.tracking_lag", 3),
                                            ("mca.tracking_lag_max_s", -0.1)])
def test_bad_settings_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ParameterError) as exc:
        load_control_params(overrides={key: value})
    assert exc.value.key == key
