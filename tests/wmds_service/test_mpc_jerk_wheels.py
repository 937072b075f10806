"""The first stage's jerk bound along the wheels (``mca.jerk_along_wheels``, issue #15): a
base at rest whose wheels point along a braking onset may change its force along them at the
tire's build-up rate (the hub torque, no steering); across them, or with the wheels pointing
different ways, the crawl bound holds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.layout import X
from plant.params import ParameterError, load_plant_params
from wmds_service.control.layout import CS
from wmds_service.control.mpc import CueingMpc, vehicle_specific_force
from wmds_service.control.params import load_control_params
from wmds_service.reference import ReferenceMotion
from wmds_service.simulation import reference_array

PLANT = load_plant_params()
DT = PLANT.solver.dt_s


def braking(seconds: float = 5.0, ax: float = -3.0, ay: float = 0.0) -> ReferenceMotion:
    """A vehicle at 10 m/s braking (and/or pushed sideways) at once from t = 0."""
    n = int(seconds / DT) + 1
    z = np.zeros(n)
    t = np.arange(n) * DT
    return ReferenceMotion(name="braking", source="test", description="", dt_s=DT, t_s=t,
                           x_m=z.copy(), y_m=z.copy(), yaw_rad=z.copy(),
                           speed_m_s=np.full(n, 10.0), ax_m_s2=np.full(n, ax),
                           ay_m_s2=np.full(n, ay), yaw_rate_rad_s=z.copy(),
                           yaw_acc_rad_s2=z.copy())


def _first_jerk(mode: int, steer: tuple[float, float, float], ax: float = -3.0,
                ay: float = 0.0) -> tuple[CueingMpc, np.ndarray]:
    """One solve at rest with the wheels at the given steer angles; returns the MPC and the
    first stage's planned jerk (earth frame) [m/s^3]."""
    ref = braking(ax=ax, ay=ay)
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.jerk_along_wheels": mode})
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    x = np.zeros(X.N)
    x[X.DELTA:X.DELTA + 3] = steer
    mpc.fill(0, mpc.period, np.zeros(CS.N), x)
    assert mpc.stats.solved == 1
    assert mpc.plan is not None
    ui = mpc._ui(0, 0)
    return mpc, mpc.plan[ui:ui + 2].copy()


def test_off_the_first_stage_keeps_the_crawl_bound() -> None:
    mpc, j = _first_jerk(0, (0.0, 0.0, 0.0))
    crawl = mpc.limits.jerk_m_s3
    assert float(np.hypot(*j)) <= crawl * (1.0 + 1e-3)
    assert mpc.stats.wheel_aligned_solves == 0


def test_wheels_along_the_onset_let_the_force_build_faster() -> None:
    """Wheels along x (and one pointing backwards: the sign is free), a braking onset along x:
    the first stage's jerk goes beyond the crawl bound, inside the along bound, and has at
    most the crawl bound across the wheels."""
    mpc, j = _first_jerk(1, (0.0, 0.02, math.pi))
    lim = mpc.limits
    assert mpc.stats.wheel_aligned_solves == 1
    assert j[0] < -1.5 * lim.jerk_m_s3  # braking: faster than the crawl bound
    assert abs(j[0]) <= lim.jerk_along_m_s3 * (1.0 + 1e-3)
    assert abs(j[1]) <= lim.jerk_m_s3 * (1.0 + 1e-3)


def test_across_the_wheels_the_crawl_bound_holds() -> None:
    """Wheels along x, the onset along y (the wheels would have to steer): the jerk across
    them stays at the crawl bound."""
    mpc, j = _first_jerk(1, (0.0, 0.0, 0.0), ax=0.0, ay=-3.0)
    crawl = mpc.limits.jerk_m_s3
    assert mpc.stats.wheel_aligned_solves == 1
    assert abs(j[1]) <= crawl * (1.0 + 1e-3)
    assert abs(j[1]) > 0.5 * crawl  # the onset is still followed at the crawl bound


def test_wheels_pointing_apart_keep_the_crawl_octagon() -> None:
    """One wheel 0.3 rad off the others (beyond asin(2 / 13.5) = 0.15 rad): no common
    direction, the crawl bound holds."""
    mpc, j = _first_jerk(1, (0.0, 0.0, 0.3))
    assert mpc.stats.wheel_aligned_solves == 0
    assert float(np.hypot(*j)) <= mpc.limits.jerk_m_s3 * (1.0 + 1e-3)


def test_the_setting_is_checked() -> None:
    with pytest.raises(ParameterError):
        load_control_params(overrides={"mca.jerk_along_wheels": 3})


def test_a_moving_base_keeps_the_crawl_octagon() -> None:
    """Above mca.jerk_wheels_max_speed_m_s (the crawl band) the wheels follow the velocity
    and the bound is not opened, aligned or not."""
    ref = braking()
    c = load_control_params(overrides={"mca.mode": "mpc", "mca.jerk_along_wheels": 1})
    mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
    cs = np.zeros(CS.N)
    cs[CS.VX_EST] = 2.0 * c.mca.jerk_wheels_max_speed_m_s
    mpc.fill(0, mpc.period, cs, np.zeros(X.N))
    assert mpc.stats.solved == 1 and mpc.plan is not None
    assert mpc.stats.wheel_aligned_solves == 0
    ui = mpc._ui(0, 0)
    assert float(np.hypot(*mpc.plan[ui:ui + 2])) <= mpc.limits.jerk_m_s3 * (1.0 + 1e-3)


def test_the_later_stages_keep_the_crawl_octagon() -> None:
    """Only the first mca.jerk_wheels_stages stages are opened: the next one stays inside
    the crawl bound."""
    mpc, _ = _first_jerk(1, (0.0, 0.0, 0.0))
    k = mpc.wheel_stages
    assert 0 < k < mpc.n
    ui = mpc._ui(k, 0)
    assert float(np.hypot(*mpc.plan[ui:ui + 2])) <= mpc.limits.jerk_m_s3 * (1.0 + 1e-3)


def test_by_default_only_with_preview() -> None:
    ref = braking()
    for preview, on in ((1, True), (0, False)):
        c = load_control_params(overrides={"mca.mode": "mpc", "mca.preview": preview})
        mpc = CueingMpc(reference_array(ref), vehicle_specific_force(ref), PLANT, c)
        assert mpc.wheels is on
