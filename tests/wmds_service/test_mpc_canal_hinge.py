"""The canals in the model-predictive MCA's QP (``mca.canal_model``, issue #15): one long-lag
state per tilt axis, so the plan knows the perceived tilt rate ``w - x``, and a hinge on it
above a fraction of the canal threshold (``mca.w_canal_hinge``: the false-cue count's convex
stand-in)."""

from __future__ import annotations

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError, load_plant_params
from wmds_service.control.layout import CS
from wmds_service.control.mpc import IW, CueingMpc, vehicle_specific_force
from wmds_service.control.params import load_control_params
from wmds_service.perception import load_perception_params, perceive
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s
PERC = load_perception_params()
THR = PERC.threshold.pitch_rate_rad_s


def reversal(seconds: float = 6.0, t_rev: float = 0.3, a: float = 1.5) -> ReferenceMotion:
    """A vehicle that brakes at ``a`` and accelerates at ``a`` from ``t_rev`` on (the car of
    sumo-stop-and-go going from braking to accelerating)."""
    n = int(seconds / DT) + 1
    t = np.arange(n) * DT
    ax = np.where(t < t_rev, -a, a)
    speed = 3.0 + np.cumsum(ax) * DT
    z = np.zeros(n)
    return ReferenceMotion(name="reversal", source="test", description="", dt_s=DT, t_s=t,
                           x_m=np.cumsum(speed) * DT, y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=speed, ax_m_s2=ax, ay_m_s2=z.copy(),
                           yaw_rate_rad_s=z.copy(), yaw_acc_rad_s2=z.copy())


def _plan(extra: dict[str, float], preview: int = 1, a: float = 0.5
          ) -> tuple[CueingMpc, np.ndarray]:
    """One solve with the cabin tilted to render the braking (asin(-a / g)); returns the MPC
    and its node states (N + 1, nx)."""
    ref = reversal(a=a)
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": preview, **extra})
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    cs = np.zeros(CS.N)
    cs[CS.TILT_X] = -np.arcsin(a / 9.81)
    mpc.fill(0, mpc.period, cs, np.zeros(X.N))
    assert mpc.stats.solved == 1
    assert mpc.plan is not None
    return mpc, mpc.plan[:(mpc.n + 1) * mpc.nx].reshape(mpc.n + 1, mpc.nx)


HINGE = {"mca.canal_model": 2, "mca.w_canal_hinge": 10.0, "mca.canal_hinge_fraction": 0.9}


def test_the_canal_state_follows_its_long_lag_exactly_over_each_stage() -> None:
    """The planned canal state at every node equals the long lag x' = (w - x) / tau_l
    integrated finely over the plan's piecewise-linear tilt rate."""
    mpc, nodes = _plan(HINGE)
    tau = PERC.canal.tau_l_pitch_s
    x = 0.0
    for k in range(mpc.n):
        w0 = nodes[k, IW]
        u = mpc.plan[mpc._ui(k, 2)]
        m = int(mpc.steps[k]) * 10
        dt = float(mpc.hs[k]) / m
        for i in range(m):
            w = w0 + u * (i + 0.5) * dt
            x += (w - x) * dt / tau
        assert nodes[k + 1, mpc.icx] == pytest.approx(x, abs=1e-6)


def test_the_long_lag_is_the_canal_model_over_the_horizon() -> None:
    """Over 3 s of a tilt rate inside the tilt-acceleration bound (tilt.max_acc_rad_s2,
    0.1 rad/s^2), w - x (the QP's perceived rate) is the full canal model's output
    (perception.perceive, with its cupula and adaptation) within 15 % of the peak."""
    t = np.arange(int(3.0 / DT)) * DT
    w = 0.1 * np.clip(np.minimum(t, 2.5 - t), 0.0, 1.0)  # ramp up, hold, ramp down to 0
    full = perceive(PERC, "pitch_rate", w, DT)
    x = np.zeros_like(w)
    e = np.exp(-DT / PERC.canal.tau_l_pitch_s)
    for i in range(1, w.shape[0]):
        x[i] = e * x[i - 1] + (1.0 - e) * w[i]
    assert np.max(np.abs((w - x) - full)) < 0.15 * np.max(np.abs(full))


def test_the_hinge_cuts_the_perceived_tilt_rate_over_its_start() -> None:
    """Braking rendered by the tilt and the car's force reversing: the plan swings the tilt
    with a perceived rate over the canal threshold; with the hinge (weight 30) the excess over
    0.9 thr, summed over the nodes (s), is less than half, each slack is that excess, and the
    canal state is the same whatever the hinge (it is what the canal makes of the rate)."""
    hinge = {**HINGE, "mca.w_canal_hinge": 30.0}
    mpc0, n0 = _plan({"mca.canal_model": 2, "mca.w_canal_hinge": 0.0})
    mpc1, n1 = _plan(hinge)
    assert not mpc0.hinge and mpc1.hinge and mpc1.hinge_axes == [0]

    def excess(mpc: CueingMpc, nodes: np.ndarray) -> np.ndarray:
        p = np.abs(nodes[1:, IW] - nodes[1:, mpc.icx])
        return np.maximum(0.0, p - 0.9 * THR)

    e0, e1 = excess(mpc0, n0), excess(mpc1, n1)
    assert np.max(e0) > 0.5 * THR  # the swing the hinge is for
    assert float(e1 @ mpc1.hs) < 0.5 * float(e0 @ mpc0.hs)
    slack = mpc1.plan[mpc1.hinge_idx]
    assert slack == pytest.approx(e1, abs=1e-4 * THR)


def test_without_preview_canal_model_2_leaves_the_plan_as_it_was() -> None:
    _, n0 = _plan({"mca.canal_model": 0}, preview=0)
    mpc, n1 = _plan(HINGE, preview=0)
    assert not mpc.canal and not mpc.hinge
    assert np.array_equal(n0, n1)


@pytest.mark.parametrize(("key", "value"), [("mca.canal_model", 3), ("mca.w_canal_hinge", -1.0),
                                            ("mca.w_canal_hinge_roll", -1.0),
                                            ("mca.canal_hinge_fraction", 0.0),
                                            ("mca.canal_quadratic", 2),
                                            ("mca.canal_hinge_speed_m_s", -0.1)])
def test_bad_canal_settings_are_named(key: str, value: float) -> None:
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        load_control_params(overrides={key: value})
