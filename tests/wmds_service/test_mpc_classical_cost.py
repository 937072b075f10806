"""MPC without preview: the cost on the deviation from the classical MCA's plan
(``mca.w_classical``, :func:`wmds_service.control.mpc.classical_rollout`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from plant.layout import X
from plant.params import GRAVITY_M_S2, ParameterError, load_plant_params
from wmds_service.control.cueing import tilt_target, tilt_track
from wmds_service.control.layout import CS
from wmds_service.control.mpc import CueingMpc, classical_rollout, vehicle_specific_force
from wmds_service.control.params import load_control_params
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s
G = GRAVITY_M_S2


def reference(ax: float, ay: float, seconds: float = 4.0) -> ReferenceMotion:
    n = int(seconds / DT) + 1
    t = np.arange(n) * DT
    speed = 5.0 + ax * t
    z = np.zeros(n)
    return ReferenceMotion(name="synthetic", source="test", description="", dt_s=DT, t_s=t,
                           x_m=np.cumsum(speed) * DT, y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=speed, ax_m_s2=np.full(n, ax), ay_m_s2=np.full(n, ay),
                           yaw_rate_rad_s=z.copy(), yaw_acc_rad_s2=z.copy())


def rollout(f: np.ndarray, heading: np.ndarray, hs: np.ndarray, p0=(0.0, 0.0), v0=(0.0, 0.0),
            th0=(0.0, 0.0), w0=(0.0, 0.0), tilt_on: float = 1.0, kv: float = 1 / 3.0,
            kd: float = 1 / 25.0, sub_dt: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    n = hs.shape[0]
    a = np.empty((n, 2))
    th = np.empty((n, 2))
    classical_rollout(np.ascontiguousarray(f, dtype=np.float64),
                      np.ascontiguousarray(heading, dtype=np.float64),
                      np.ascontiguousarray(hs, dtype=np.float64), np.array(p0), np.array(v0),
                      np.array(th0), np.array(w0), G, tilt_on, 0.1, 0.1, 0.2, kv, kd, sub_dt,
                      a, th)
    return a, th


def test_rollout_tilt_is_the_classical_tracker_step_by_step() -> None:
    """Substeps of 1 ms, no washout: the tilt after each stage is the loop's own tracker
    (cueing.tilt_track toward tilt_target) stepped at 1 ms, and the base takes the rest of the
    force (f - g sin theta), for a force beyond the tilt limit on x and a small one on y."""
    hs = np.array([0.1, 0.15, 0.225, 0.5, 1.0, 2.0])
    f = np.tile([3.0, -0.4], (hs.shape[0], 1))
    a, th = rollout(f, np.zeros(hs.shape[0]), hs, kv=0.0, kd=0.0)
    state = [(0.0, 0.0), (0.0, 0.0)]
    for k, h in enumerate(hs):
        for _ in range(int(round(h / 0.001))):
            state = [tilt_track(state[i][0], state[i][1], tilt_target(f[k, i], G, 0.2), 0.1,
                                0.1, 0.001) for i in range(2)]
        for i in range(2):
            assert th[k, i] == pytest.approx(state[i][0], abs=1e-12)
            assert a[k, i] == pytest.approx(f[k, i] - G * math.sin(state[i][0]), abs=1e-12)
    assert th[-1, 0] == pytest.approx(0.2, abs=1e-9)  # held at the angle limit
    assert th[-1, 1] == pytest.approx(math.asin(-0.4 / G), abs=1e-9)


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, -2.0])
def test_rollout_washout_is_the_damped_oscillator(heading: float) -> None:
    """Tilt off, a constant platform-frame force F at a fixed heading: the base obeys
    p'' = R F - kv p' - kd p (the washout of paper Fig. 3), solved exactly by the matrix
    exponential; the rollout's acceleration at each stage's end matches it to O(dt)."""
    hs = np.full(12, 0.5)
    fp = np.array([0.8, -0.3])
    kv, kd = 1 / 3.0, 1 / 25.0
    a, _ = rollout(np.tile(fp, (12, 1)), np.full(12, heading), hs, p0=(1.0, -2.0),
                   v0=(0.5, 0.2), tilt_on=0.0, kv=kv, kd=kd)
    c, s = math.cos(heading), math.sin(heading)
    fe = np.array([c * fp[0] - s * fp[1], s * fp[0] + c * fp[1]])
    m = np.array([[0.0, 1.0], [-kd, -kv]])
    t_end = np.cumsum(hs)
    for ax, (p0, v0) in enumerate(((1.0, 0.5), (-2.0, 0.2))):
        x_ss = np.array([fe[ax] / kd, 0.0])
        for k, t in enumerate(t_end):
            p, v = x_ss + expm(m * t) @ (np.array([p0, v0]) - x_ss)
            assert a[k, ax] == pytest.approx(fe[ax] - kv * v - kd * p, abs=2e-3)


def _mpc(preview: str, w: float, ax: float = -1.0) -> CueingMpc:
    ref = reference(ax, 0.0)
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": preview,
                                       "mca.w_classical": w})
    return CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)


def test_the_cost_acts_only_without_preview() -> None:
    """With preview the QP is the one without the term (P and q equal), so the preview MPC
    is unchanged; without preview the term adds to P's diagonal on a and theta."""
    on, off = _mpc("true", 1.0), _mpc("true", 0.0)
    assert on.w_cls == 0.0
    assert np.array_equal(on.P.toarray(), off.P.toarray())
    assert np.array_equal(on.q, off.q)
    live, bare = _mpc("false", 1.0), _mpc("false", 0.0)
    d = np.diag(live.P.toarray()) - np.diag(bare.P.toarray())
    changed = np.flatnonzero(np.abs(d) > 1e-6)
    expect = sorted(live._xi(k, j) for k in range(1, live.n + 1)
                    for j in (4, 5, 6, 7))  # IA, IA+1, ITH, ITH+1
    assert changed.tolist() == expect


def test_a_heavy_weight_makes_the_plan_the_classical_one() -> None:
    """The vehicle brakes at 1 m/s^2 and the base already decelerates at 1 m/s^2 (so the
    classical command, which ramps its tilt at 0.1 rad/s, is reachable under the jerk bound):
    with w_classical = 1e4 every node's acceleration and tilt are the rollout's, within a
    small fraction of how far they are from it without the term."""
    def deviation(w: float) -> tuple[float, float]:
        mpc = _mpc("false", w)
        mpc.a_cmd[:] = (-1.0, 0.0)
        mpc.fill(0, mpc.period, np.zeros(CS.N), np.zeros(X.N))
        assert mpc.stats.solved == 1 and mpc.plan is not None
        f, heading = mpc._prediction(0, 0.0)
        a_cl, th_cl = rollout(f, heading, mpc.hs.astype(np.float64), sub_dt=0.02)
        nodes = mpc.plan[:(mpc.n + 1) * 14].reshape(mpc.n + 1, 14)[1:]
        return (float(np.max(np.abs(nodes[:, 4:6] - a_cl))),
                float(np.max(np.abs(nodes[:, 6:8] - th_cl))))
    da_heavy, dt_heavy = deviation(1e4)
    da_free, dt_free = deviation(0.0)
    # the tilt within 5 mrad: the QP's tilt acceleration is held over a stage, the tracker's
    # switches inside one (measured 2.4 mrad, against 51 mrad without the term)
    assert da_heavy < 0.01 and dt_heavy < 0.005
    assert da_free > 10 * da_heavy and dt_free > 10 * dt_heavy


@pytest.mark.parametrize(("key", "value"), [("mca.w_classical", -1.0),
                                            ("mca.classical_substep_s", 0.0),
                                            ("mca.classical_substep_s", 0.5)])
def test_bad_settings_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ParameterError) as exc:
        load_control_params(overrides={key: value})
    assert exc.value.key == key
