"""The rest deadband of the model-predictive MCA (``mca.w_rest_l1``, issue #15): an L1 cost on
the planned base acceleration while the base stands, so that a small washout demand the
standing wheels would not deliver is not planned (and the tilt not set against it)."""

from __future__ import annotations

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError, load_plant_params
from wmds_service.control.layout import CS, REF
from wmds_service.control.mpc import IA, IP, IV, CueingMpc, vehicle_specific_force
from wmds_service.control.params import load_control_params
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s
HOLD_BAND = 0.5  # m/s^2: 3 mc.hold_force_n / m, below it the standing wheels hold their steer


def standing(seconds: float = 5.0) -> ReferenceMotion:
    n = int(seconds / DT) + 1
    z = np.zeros(n)
    return ReferenceMotion(name="standing", source="test", description="", dt_s=DT,
                           t_s=np.arange(n) * DT, x_m=z.copy(), y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=z.copy(), ax_m_s2=z.copy(), ay_m_s2=z.copy(),
                           yaw_rate_rad_s=z.copy(), yaw_acc_rad_s2=z.copy())


def _plan(w: float, p0: tuple[float, float], v0: tuple[float, float] = (0.0, 0.0),
          preview: int = 1, mode: int = 1) -> tuple[CueingMpc, np.ndarray]:
    """One solve for a base at p0 with velocity v0 while the vehicle stands; returns the
    MPC and the plan's node accelerations (N, 2) [m/s^2]."""
    ref = standing()
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": preview,
                                       "mca.w_rest_l1": w, "mca.rest_deadband": mode})
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    cs = np.zeros(CS.N)
    cs[CS.PX_EST], cs[CS.PY_EST] = p0
    cs[CS.VX_EST], cs[CS.VY_EST] = v0
    mpc.fill(0, mpc.period, cs, np.zeros(X.N))
    assert mpc.stats.solved == 1
    assert mpc.plan is not None
    nodes = mpc.plan[:(mpc.n + 1) * mpc.nx].reshape(mpc.n + 1, mpc.nx)
    return mpc, nodes[1:, IA:IA + 2]


@pytest.mark.parametrize("preview", [1, 0])
def test_a_standing_base_slightly_off_centre_plans_no_acceleration(preview: int) -> None:
    """A standing base 0.32 m off the hall centre under a standing vehicle: without the
    deadband the washout plans a demand inside the hold band (which the standing wheels do
    not deliver); with it every node's acceleration is zero and so is the demand written for
    the next period."""
    _, acc0 = _plan(0.0, (0.2, 0.25), preview=preview)
    peak0 = float(np.max(np.hypot(acc0[:, 0], acc0[:, 1])))
    assert 0.02 < peak0 < HOLD_BAND  # the held demand the deadband is for
    mpc, acc = _plan(30.0, (0.2, 0.25), preview=preview)
    assert float(np.max(np.abs(acc))) < 1e-3 * peak0 / 0.02
    rows = mpc.refs[0:mpc.period]
    assert float(np.max(np.abs(rows[:, REF.MPC_AX_E]))) < 1e-3
    assert float(np.max(np.abs(rows[:, REF.MPC_AY_E]))) < 1e-3
    # nothing to render and no acceleration to mask: the tilt stays level
    assert float(np.max(np.abs(rows[:, REF.MPC_TILT_X]))) < 1e-4
    assert float(np.max(np.abs(rows[:, REF.MPC_TILT_Y]))) < 1e-4


def test_a_base_far_off_centre_is_still_washed_out() -> None:
    """3 m off the centre the washout is worth more than the deadband's weight: the plan
    demands more than the hold band, which the standing wheels turn to and deliver."""
    _, acc = _plan(30.0, (2.0, 2.2))
    assert float(np.max(np.hypot(acc[:, 0], acc[:, 1]))) > HOLD_BAND


def test_the_epigraph_holds_and_a_moving_base_plans_as_without_it() -> None:
    """The extra variables bound |a| from above on every node and axis (tight where they
    are weighted); above mca.rest_speed_m_s the weight is 0 and the second solver plans on
    the QP without the deadband: the plan is the one without the option, bit for bit."""
    mpc, _ = _plan(30.0, (0.2, 0.25))
    assert mpc.plan is not None and mpc.plan.shape[0] == mpc.nz
    assert mpc.stats.rest_deadband_solves == 1
    for k in range(1, mpc.n + 1):
        for ax in range(2):
            t = mpc.plan[mpc._ti(k, ax)]
            a = mpc.plan[mpc._xi(k, IA + ax)]
            assert t >= abs(a) - 1e-6
            assert t == pytest.approx(abs(a), abs=1e-3)
    v0 = (0.5, -0.2)
    off, acc_off = _plan(0.0, (1.0, -0.5), v0)
    on, acc_on = _plan(30.0, (1.0, -0.5), v0)
    assert on.rest_weight(*v0) == 0.0 and on.stats.rest_deadband_solves == 0
    assert float(np.max(np.abs(acc_off))) > 0.05
    assert on.plan is not None and off.plan is not None
    assert on.plan.shape[0] == on.nz_base == off.nz
    assert np.array_equal(on.plan, off.plan)
    assert np.array_equal(on.refs[:on.period], off.refs[:off.period])
    assert np.array_equal(acc_on, acc_off)
    assert IP == 0 and IV == 2  # the layout the comparisons above rely on


def test_rest_weight_fades_linearly_to_the_rest_speed() -> None:
    mpc, _ = _plan(30.0, (0.0, 0.0))
    v_r = mpc.control.mca.rest_speed_m_s
    assert mpc.rest_weight(0.0, 0.0) == 30.0
    assert mpc.rest_weight(0.3 * v_r, 0.4 * v_r) == pytest.approx(30.0 * 0.5)
    assert mpc.rest_weight(v_r, 0.0) == 0.0
    assert mpc.rest_weight(0.0, -2.0 * v_r) == 0.0


@pytest.mark.parametrize(("mode", "preview", "weight", "on"),
                         [(2, 1, 30.0, True), (2, 0, 30.0, False), (1, 0, 30.0, True),
                          (0, 1, 30.0, False), (1, 1, 0.0, False)])
def test_the_setting_and_the_qp_without_it(mode: int, preview: int, weight: float,
                                           on: bool) -> None:
    """rest_deadband 2 (the default): only with preview; off (or a weight of 0) adds no
    variable, so the QP is the one before the option."""
    ref = standing()
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": preview,
                                       "mca.rest_deadband": mode, "mca.w_rest_l1": weight})
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    assert mpc.l1 is on
    # (plus the canal hinge's slacks, mca.w_canal_hinge, before the deadband's variables)
    assert mpc.nz == (mpc.n + 1) * mpc.nx + mpc.n * 4 + mpc.n + mpc.nhinge \
        + (2 * mpc.n if on else 0)
    assert load_control_params().mca.rest_deadband == 2


@pytest.mark.parametrize(("key", "value"), [("mca.w_rest_l1", -1.0),
                                            ("mca.rest_speed_m_s", 0.0),
                                            ("mca.rest_deadband", 3)])
def test_bad_settings_name_the_field(key: str, value: float) -> None:
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        load_control_params(overrides={key: value})


def test_closed_loop_a_standing_base_is_not_given_a_demand_it_does_not_follow() -> None:
    """sumo-reverse-park with preview (hall 10 m): where the base stands in the last 20 s
    (the car parked), without the deadband the MPC holds a demand the base does not follow and
    tilts against it, a steady perceived error of about half the fy threshold; with it the
    demand there is zero and the tilt renders only what the car does."""
    from wmds_service.control.layout import D
    from wmds_service.perception import perceived_signals
    from wmds_service.runner import prepare_job, run_job

    out = {}
    for mode in (0, 2):
        res, _ = run_job(prepare_job("sumo-reverse-park", "dynCLC", None, {
            "mca.mode": "mpc", "mca.rest_deadband": mode, "workspace.limit_m": 10.0}))
        st = np.asarray(res.states[1:], dtype=np.float64)
        speed = np.hypot(st[:, X.VEL_X], st[:, X.VEL_Y])
        t = np.asarray(res.t_s[:speed.shape[0]])
        stand = (speed < 0.005) & (t > t[-1] - 20.0)
        dem = np.hypot(np.asarray(res.diagnostics[:, D.AX_DEM], dtype=np.float64),
                       np.asarray(res.diagnostics[:, D.AY_DEM], dtype=np.float64))
        sig = perceived_signals(res)
        err = np.hypot(sig["fx"][0] - sig["fx"][1], sig["fy"][0] - sig["fy"][1])
        out[mode] = (int(np.count_nonzero(stand)), float(np.median(dem[stand])),
                     float(np.median(err[stand])))
    n_off, dem_off, err_off = out[0]
    n_on, dem_on, err_on = out[2]
    assert n_off > 10000 and n_on > 10000  # the base stands for > 10 s in both runs
    assert dem_off > 0.05  # the held demand [m/s^2]
    assert err_off > 0.01  # and its perceived error [m/s^2] (fy threshold 0.057)
    assert dem_on < 1e-6
    assert err_on < 0.1 * err_off
