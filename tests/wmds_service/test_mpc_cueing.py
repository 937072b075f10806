"""Model-predictive cueing (``mca.mode = mpc``): hall, tilt limits, perceived error, fall backs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError, load_plant_params
from wmds_service.control.layout import D
from wmds_service.control.mpc import hall_faces, platform_limits
from wmds_service.control.params import get_setup, load_control_params, static_loaded_radius_m
from wmds_service.metrics import compute_metrics
from wmds_service.perception import perception_metrics
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import simulate

PLANT = load_plant_params()
DT = PLANT.solver.dt_s
SETUP = get_setup("dynCLC")


def reference(ax: np.ndarray, ay: np.ndarray, name: str = "synthetic") -> ReferenceMotion:
    """A planar reference from its accelerations (heading fixed: the MCA reads ax, ay)."""
    n = ax.shape[0]
    t = np.arange(n) * DT
    speed = 5.0 + np.cumsum(ax) * DT
    z = np.zeros(n)
    return ReferenceMotion(name=name, source="test", description="", dt_s=DT, t_s=t,
                           x_m=np.cumsum(speed) * DT, y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=speed, ax_m_s2=ax, ay_m_s2=ay, yaw_rate_rad_s=z.copy(),
                           yaw_acc_rad_s2=z.copy())


def control(**mca: float | str) -> object:
    return load_control_params(overrides={f"mca.{k}": v for k, v in mca.items()})


def distance(result) -> np.ndarray:
    px = result.states[:, X.POS_X].astype(np.float64)
    py = result.states[:, X.POS_Y].astype(np.float64)
    return np.hypot(px - px[0], py - py[0])


def test_mode_names_and_errors() -> None:
    assert load_control_params().mca.mode == 0
    assert load_control_params(overrides={"mca.mode": "mpc"}).mca.mode == 1
    assert load_control_params(overrides={"mca.mode": 1, "mca.preview": "false"}).mca.preview == 0
    with pytest.raises(ParameterError) as exc:
        load_control_params(overrides={"mca.mode": "fancy"})
    assert exc.value.key == "mca.mode" and "mpc" in exc.value.choices
    with pytest.raises(ParameterError, match="mca.preview"):
        load_control_params(overrides={"mca.preview": "maybe"})
    with pytest.raises(ParameterError, match="mca.hall_x_m"):
        load_control_params(overrides={"mca.hall_x_m": 20.0})


def test_platform_limits_from_the_plant() -> None:
    c = load_control_params()
    lim = platform_limits(PLANT, c)
    g = 9.80665
    assert lim.accel_friction_m_s2 == pytest.approx(c.mc.friction_limit * g)
    # 3 hub motors at 1125 N m (paper Table 3) on the loaded radius, 1200 kg (Table 2)
    r = static_loaded_radius_m(PLANT)
    assert 0.12 < r < 0.15
    assert lim.accel_motor_m_s2 == pytest.approx(3 * 1125.0 / (r * 1200.0), rel=1e-12)
    assert lim.accel_m_s2 == pytest.approx(c.mca.capability_fraction * lim.accel_friction_m_s2)
    # the tire's force build-up (13.5 m/s^3) is above the MC's crawl bound: that one holds
    assert lim.force_rate_1_s == pytest.approx(c.mc.low_speed_m_s / 0.3277, rel=1e-3)
    assert lim.accel_m_s2 * lim.force_rate_1_s > c.mc.steer_jerk_limit_m_s3
    assert lim.jerk_m_s3 == c.mc.steer_jerk_limit_m_s3
    off = load_control_params(overrides={"mc.steer_jerk_limit_m_s3": 0.0})
    assert platform_limits(PLANT, off).jerk_m_s3 == pytest.approx(
        lim.accel_m_s2 * lim.force_rate_1_s, rel=1e-12)


def test_hall_polygon_lies_inside_the_circle() -> None:
    c = control(hall_radius_m=10.0, hall_margin_m=0.5, hall_faces=12)
    n, b = hall_faces(c)
    # the polygon's vertices (intersections of neighbouring faces) lie on r = 9.5
    for i in range(n.shape[0]):
        j = (i + 1) % n.shape[0]
        v = np.linalg.solve(np.vstack((n[i], n[j])), np.array([b[i], b[j]]))
        assert math.hypot(*v) == pytest.approx(9.5, rel=1e-12)
    n, b = hall_faces(control(hall_x_m=20.0, hall_y_m=12.0, hall_margin_m=0.5))
    assert sorted(b) == [5.5, 5.5, 9.5, 9.5]


def test_hall_holds_on_a_long_straight_acceleration() -> None:
    """4 m/s^2 for 25 s: the tilt gives 1.95 m/s^2, the classical washout lets the rest
    drive the base far out of a 5 m hall; the MPC stays inside."""
    n = int(25.0 / DT) + 1
    ref = reference(np.full(n, 4.0), np.zeros(n))
    classical = simulate(ref, SETUP, PLANT, load_control_params())
    assert distance(classical).max() > 8.0  # the scenario does push out
    res = simulate(ref, SETUP, PLANT, control(mode="mpc", hall_radius_m=5.0))
    assert np.isfinite(res.states).all()
    assert distance(res).max() <= 5.0
    assert res.cueing is not None and res.cueing["fallback_classical"] == 0


def test_step_tracked_up_to_the_tilt_limit_and_no_further() -> None:
    n = int(12.0 / DT) + 1
    ay = np.where(np.arange(n) * DT >= 1.0, 3.0, 0.0)
    ref = reference(np.zeros(n), ay)
    c = control(mode="mpc")
    res = simulate(ref, SETUP, PLANT, c, record_dtype=np.float64)
    tilt = res.diagnostics[:, D.TILT_Y]
    rate = np.diff(tilt, prepend=0.0) / DT
    assert tilt.max() >= 0.19  # up to the limit (3 m/s^2 needs more than 0.2 rad)
    assert np.abs(tilt).max() <= c.tilt.max_angle_rad + 1e-12
    assert np.abs(rate).max() <= c.tilt.max_rate_rad_s + 1e-9
    assert np.abs(np.diff(rate)).max() / DT <= c.tilt.max_acc_rad_s2 * (1 + 1e-6)


def test_mpc_beats_classical_with_the_boundary_far_away() -> None:
    n = int(20.0 / DT) + 1
    t = np.arange(n) * DT
    ax = 2.5 * np.exp(-((t - 5.0) / 1.5) ** 2) - 2.0 * np.exp(-((t - 13.0) / 2.0) ** 2)
    ay = 2.0 * np.sin(2 * math.pi * 0.15 * t) * (t > 2.0)
    ref = reference(ax, ay)
    classical = perception_metrics(simulate(ref, SETUP, PLANT, load_control_params()))
    mpc = perception_metrics(simulate(ref, SETUP, PLANT, control(
        mode="mpc", preview="true", hall_radius_m=1000.0)))
    assert mpc["score"] < classical["score"]
    assert mpc["fx"]["rms_error"] < classical["fx"]["rms_error"]


@pytest.mark.parametrize("solver", ["osqp", "piqp"])
def test_solver_failure_falls_back_and_the_run_ends_finite(monkeypatch, solver: str) -> None:
    import osqp
    import piqp

    calls = [0]
    if solver == "osqp":
        real = osqp.OSQP

        class Failing:
            """The real solver, whose solves from the 4th on stop at the iteration limit."""

            def __init__(self) -> None:
                self._s = real()

            def setup(self, *a, **kw):
                return self._s.setup(*a, **kw)

            def update(self, **kw):
                return self._s.update(**kw)

            def update_settings(self, **kw):
                return self._s.update_settings(**kw)

            def solve(self, **kw):
                calls[0] += 1
                res = self._s.solve(**kw)
                if calls[0] > 3:
                    res.info.status_val = osqp.SolverStatus.OSQP_MAX_ITER_REACHED
                return res

        monkeypatch.setattr(osqp, "OSQP", Failing)
    else:
        real_piqp = piqp.SparseSolver

        class FailingPiqp:
            """The real PIQP solver, whose solves from the 4th on report the iteration
            limit (and a solution of NaN)."""

            def __init__(self) -> None:
                self._s = real_piqp()
                self.settings = self._s.settings

            def setup(self, *a, **kw):
                return self._s.setup(*a, **kw)

            def update(self, **kw):
                return self._s.update(**kw)

            @property
            def result(self):
                return self._s.result

            def solve(self):
                calls[0] += 1
                status = self._s.solve()
                return status if calls[0] <= 3 else piqp.Status.PIQP_MAX_ITER_REACHED

        monkeypatch.setattr(piqp, "SparseSolver", FailingPiqp)
    n = int(3.0 / DT) + 1
    ref = reference(np.full(n, 1.0), np.full(n, 0.5))
    c = control(mode="mpc", solver=solver, fallback_hold_s=0.5)
    res = simulate(ref, SETUP, PLANT, c)
    m = compute_metrics(res, overrides={})
    assert m["finite"]
    mc = m["mca"]
    assert mc["solver"] == solver
    period = c.mca.solve_period_s
    assert mc["solves"] == round(3.0 / period)
    assert 1 <= mc["solved"] <= 3  # only the first three solves may succeed
    assert mc["solved"] + mc["fallback_shifted"] + mc["fallback_classical"] == mc["solves"]
    # the previous plan carries on for at most 0.5 s, then classical
    hold = round(0.5 / period)
    assert 1 <= mc["fallback_shifted"] <= hold
    assert mc["fallback_classical"] >= mc["solves"] - 3 - hold
    # the classical fall back moves the tilt toward the reference again
    assert res.diagnostics[-1, D.TILT_X] > 0.0


def test_stage_grid_covers_the_horizon_and_grows() -> None:
    from wmds_service.control.mpc import stage_steps

    c = control(step_s=0.1, stage_growth=1.5, horizon_s=3.0)
    steps = stage_steps(c, DT)
    assert steps.sum() == round(3.0 / DT) and steps[0] == round(0.1 / DT)
    # 0.1 s x 1.5^k rounded to whole steps; the last takes the rest (0.922 s < 1.139 s)
    assert steps.tolist() == [100, 150, 225, 338, 506, 759, 922]
    uniform = stage_steps(control(step_s=0.2, stage_growth=1.0, horizon_s=3.0), DT)
    assert uniform.tolist() == [200] * 15
    with pytest.raises(ParameterError, match="mca.stage_growth"):
        control(stage_growth=0.5)
    with pytest.raises(ParameterError) as exc:
        control(solver="cplex")
    assert exc.value.key == "mca.solver" and "piqp" in exc.value.choices


def test_both_solvers_give_the_same_optimum() -> None:
    """One QP (a 2 m/s^2 longitudinal pulse ahead, from rest), solved by OSQP and by PIQP:
    both solutions feasible and of the same cost, to the solvers' tolerance (the cost is
    flat in some directions, so the plans themselves may differ slightly)."""
    import scipy.sparse as sp

    from wmds_service.control.layout import CS
    from wmds_service.control.mpc import CueingMpc, vehicle_specific_force
    from wmds_service.simulation import reference_array

    n = int(5.0 / DT) + 1
    t = np.arange(n) * DT
    ref = reference(2.0 * np.exp(-((t - 1.5) / 0.6) ** 2), 0.8 * (t > 0.5))
    costs = []
    for solver in ("osqp", "piqp"):
        c = control(mode="mpc", solver=solver, eps=1e-6, max_iter=50000)
        refs = reference_array(ref)
        mpc = CueingMpc(refs, vehicle_specific_force(ref), PLANT, c)
        mpc.fill(0, mpc.period, np.zeros(CS.N), np.zeros(X.N))
        assert mpc.stats.solved == 1 and mpc.plan is not None
        x = mpc.plan / mpc.dscale  # the solver's (scaled) variables
        p_full = mpc.P + sp.triu(mpc.P, 1).T
        costs.append(0.5 * x @ (p_full @ x) + mpc.q @ x)
        ax = mpc.A @ x  # the constraints of the last update: l <= A x <= u
        a = mpc.A.copy()
        # (the entries set per solve, heading and jerk directions, are in the solver only)
        a.data[mpc.var_idx] = np.nan
        rows = np.unique(sp.coo_matrix(a).row[np.isnan(sp.coo_matrix(a).data)])
        ok = np.setdiff1d(np.arange(ax.shape[0]), rows)
        assert np.all(ax[ok] >= mpc.l[ok] - 1e-4) and np.all(ax[ok] <= mpc.u[ok] + 1e-4)
        assert np.abs(refs[:mpc.period, 7]).max() > 0.01  # the plan does accelerate the base
    assert costs[0] > 1.0  # a real trade-off, not an empty plan
    assert costs[0] == pytest.approx(costs[1], rel=1e-3)


@pytest.mark.parametrize("solver", ["osqp", "piqp"])
def test_mpc_runs_are_deterministic(solver: str) -> None:
    n = int(3.0 / DT) + 1
    t = np.arange(n) * DT
    ref = reference(1.5 * np.sin(2 * math.pi * 0.3 * t), 1.0 * np.cos(2 * math.pi * 0.2 * t))
    c = control(mode="mpc", solver=solver)
    a = simulate(ref, SETUP, PLANT, c, record_dtype=np.float64)
    b = simulate(ref, SETUP, PLANT, c, record_dtype=np.float64)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.cueing is not None and a.cueing == b.cueing | {
        k: a.cueing[k] for k in ("solve_time_ms", "solve_cpu_ms")}
    if solver == "piqp":  # the interior point converges on every solve (OSQP: most)
        assert a.cueing["solved"] == a.cueing["solves"]


def test_iteration_limit_falls_back_to_classical() -> None:
    n = int(2.0 / DT) + 1
    ref = reference(np.full(n, 1.0), np.zeros(n))
    cl = simulate(ref, SETUP, PLANT, load_control_params())
    res = simulate(ref, SETUP, PLANT, control(mode="mpc", max_iter=1))
    assert res.cueing is not None
    assert res.cueing["solved"] == 0 and res.cueing["fallback_classical"] == res.cueing["solves"]
    # every step classical: the same run as the classical MCA
    np.testing.assert_array_equal(res.states, cl.states)


def test_job_hall_reaches_the_mpc_and_bad_halls_are_named() -> None:
    from wmds_service.errors import InputError
    from wmds_service.runner import prepare_job

    job = prepare_job("standstill", "dynCLC", 1.0, {"mca.mode": "mpc", "workspace.limit_m": 7.5})
    assert job.control.mca.mode == 1 and job.control.mca.hall_radius_m == 7.5
    # a classical job's parameter set is untouched by the hall
    cl = prepare_job("standstill", "dynCLC", 1.0, {"workspace.limit_m": 7.5})
    assert cl.control == prepare_job("standstill", "dynCLC", 1.0).control
    rect = prepare_job("standstill", "dynCLC", 1.0, {"mca.mode": "mpc",
                                                     "workspace.hall_m": "20x12"})
    assert (rect.control.mca.hall_x_m, rect.control.mca.hall_y_m) == (20.0, 12.0)
    for bad in ("20", "20x-1", "axb"):
        with pytest.raises(InputError) as exc:
            prepare_job("standstill", "dynCLC", 1.0, {"workspace.hall_m": bad})
        assert exc.value.field == "params.workspace.hall_m"
    with pytest.raises(InputError) as exc:
        prepare_job("standstill", "dynCLC", 1.0, {"mca.mode": "hexapod"})
    assert exc.value.field == "params.mca.mode" and "mpc" in exc.value.choices


@pytest.mark.parametrize("passthrough", [0, 1])
def test_without_preview_the_onset_since_the_solve_passes_through(passthrough: int) -> None:
    """A 1 m/s^2 step of the vehicle's ax 40 ms after a solve (heading 0): with the pass-through
    the demand steps by it at that step (the plan's own jerk ramp adds < 2 m/s^3 x 1 ms),
    without it the demand only ramps; the next solve starts from the acceleration reached."""
    from wmds_service.control.layout import CS, REF
    from wmds_service.control.mpc import CueingMpc, vehicle_specific_force
    from wmds_service.simulation import reference_array

    n = int(2.0 / DT) + 1
    ax = np.where(np.arange(n) >= 40, 1.0, 0.0)
    ref = reference(ax, np.zeros(n))
    c = control(mode="mpc", preview="false", onset_passthrough=passthrough)
    refs = reference_array(ref)
    mpc = CueingMpc(refs, vehicle_specific_force(ref), PLANT, c)
    mpc.fill(0, mpc.period, np.zeros(CS.N), np.zeros(X.N))
    dem = refs[:mpc.period, REF.MPC_AX_E]
    jump = dem[40] - dem[39]
    if passthrough:
        assert jump == pytest.approx(1.0, abs=2.0 * DT * 1.01)
        assert mpc.a_cmd[0] == pytest.approx(dem[-1], abs=1e-12)
    else:
        assert abs(jump) <= 2.0 * DT * 1.01


@pytest.mark.parametrize(("setting", "preview", "along"), [
    (0, "true", 0), (1, "true", 1), (2, "true", 0), (2, "false", 1), (0, "false", 0)])
def test_jerk_bound_along_and_across_the_force(setting: int, preview: str, along: int) -> None:
    """The base already accelerates at 1.5 m/s^2 along x and the vehicle brakes at 3 m/s^2
    with a lateral 1 m/s^2 onset: with mca.jerk_along_force the plan may change the force
    along its direction at the tire's rate (13.5 m/s^3) but turns it at most at the MC's crawl
    bound (2 m/s^3); without it, the crawl bound holds both ways (octagon). Setting 2: only
    without preview. (mca.jerk_along_wheels off: the wheels at 0 point along x, which would
    open the first stages along x; test_mpc_jerk_wheels.py)"""
    from wmds_service.control.layout import CS
    from wmds_service.control.mpc import CueingMpc, vehicle_specific_force
    from wmds_service.simulation import reference_array

    n = int(4.0 / DT) + 1
    ref = reference(np.full(n, -3.0), np.full(n, 1.0))
    c = control(mode="mpc", jerk_along_force=setting, preview=preview, jerk_along_wheels=0)
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    mpc.a_cmd[:] = (1.5, 0.0)
    mpc.fill(0, mpc.period, np.zeros(CS.N), np.zeros(X.N))
    assert mpc.stats.solved == 1 and mpc.plan is not None
    jx, jy = mpc.plan[mpc._ui(0, 0)], mpc.plan[mpc._ui(0, 1)]
    slow = c.mc.steer_jerk_limit_m_s3
    if along:
        assert jx < -1.5 * slow  # braking faster than the crawl bound, along the force
        assert abs(jy) <= slow * 1.01
        lo, hi = mpc._jerk_bounds(np.array([[1.5, 0.0], [0.1, 0.0]] + [[0.0, 0.0]] * (mpc.n - 2)))
        assert hi[0].tolist() == pytest.approx([mpc.limits.jerk_along_m_s3, slow])
        assert hi[1].tolist() == pytest.approx([slow / math.sqrt(2)] * 2)  # below the hold force
    else:
        assert math.hypot(jx, jy) <= slow * 1.01


def test_mpc_mode_keeps_the_heading_on_the_vehicles_at_a_crawl() -> None:
    """The vehicle crawls at 0.2 m/s and turns 0.4 rad (smooth 2 s ramp). The classical MCA's
    yaw-orientation feedback fades out below mc.low_speed_m_s, so its heading error stays;
    the MPC plans with the heading on the vehicle's and keeps the feedback at every speed."""
    from wmds_service.control.params import get_setup as setup_named

    n = int(6.0 / DT) + 1
    t = np.arange(n) * DT
    s = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    yaw = 0.4 * (3 * s ** 2 - 2 * s ** 3)
    r = np.gradient(yaw, DT)
    v = np.full(n, 0.2)
    ref = ReferenceMotion(name="crawl-turn", source="test", description="", dt_s=DT, t_s=t,
                          x_m=np.cumsum(v * np.cos(yaw)) * DT, y_m=np.cumsum(v * np.sin(yaw)) * DT,
                          yaw_rad=yaw, speed_m_s=v, ax_m_s2=np.zeros(n), ay_m_s2=v * r,
                          yaw_rate_rad_s=r, yaw_acc_rad_s2=np.gradient(r, DT))
    end = {}
    for mode in ("classical", "mpc"):
        res = simulate(ref, setup_named("dynCLC"), PLANT, control(mode=mode),
                       record_dtype=np.float64)
        end[mode] = abs(res.states[-1, X.PSI] - yaw[-1])
    assert end["classical"] > 0.03  # the faded feedback leaves it
    assert end["mpc"] < 0.02 and end["mpc"] < 0.5 * end["classical"]


def test_apply_plan_holds_the_tilt_bounds_and_matches_plain_python() -> None:
    """The per-step apply kernel: a tilt acceleration far past its bound from near the angle
    limit stops on the limit without exceeding the rate or acceleration bounds; the compiled
    kernel gives the plain-Python function's rows bit for bit."""
    from wmds_service.control.layout import REF
    from wmds_service.control.mpc import apply_plan

    c = load_control_params().tilt
    rows = []
    for fn in (getattr(apply_plan, "py_func", apply_plan), apply_plan):
        refs = np.zeros((3000, REF.N))
        a = np.array([0.5, 0.0])
        th = np.array([0.15, -0.05])
        w = np.array([0.08, 0.0])
        fn(refs, 0, 3000, 2.0, 30.0, 5.0, -5.0, a, th, w, 2.2, c.max_acc_rad_s2,
           c.max_rate_rad_s, c.max_angle_rad, DT)
        rows.append(refs)
        tilt = np.concatenate(([0.15], refs[:, REF.MPC_TILT_X]))
        rate = np.concatenate(([0.08], refs[:, REF.MPC_TILT_X_RATE]))
        assert tilt.max() <= c.max_angle_rad + 1e-15
        assert tilt[-1] >= c.max_angle_rad - 1e-6 and abs(rate[-1]) < 1e-3  # at rest on it
        assert np.abs(rate).max() <= c.max_rate_rad_s + 1e-15
        assert np.abs(np.diff(rate)).max() <= c.max_acc_rad_s2 * DT * (1 + 1e-9)
        acc = np.hypot(refs[:, REF.MPC_AX_E], refs[:, REF.MPC_AY_E])
        assert acc.max() <= 2.2 + 1e-12 and acc[-1] == pytest.approx(2.2)
    np.testing.assert_array_equal(rows[0], rows[1])
