"""Motion cueing (paper §3.1): tilt coordination within the perception thresholds, and
washout bringing the base back (with the open-loop limits measured)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from plant import model as plant_model
from plant.layout import U, X
from plant.params import PlantParams
from plant.plant_tire import load_plant_tire
from plant.tire import TireParameters, mf52_forces
from wmds_service import simulation as simulation_module
from wmds_service.control import params as control_params_module
from wmds_service.control.cueing import tilt_track
from wmds_service.control.layout import D
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    load_control_params,
)
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.paper import build_reference
from wmds_service.simulation import simulate

# independent geometry and mass (paper Table 2)
G = 9.80665
MASS_KG = 1200.0
IZZ_KG_M2 = 945.0 + 3 * 1.09  # platform + steer units: the moment the allocation produces

# --------------------------------------------------------------------------- tilt
def _track(target: np.ndarray, rate_max: float, acc_max: float, dt: float) -> np.ndarray:
    theta, rate = 0.0, 0.0
    out = np.empty((len(target), 2))
    for k, tgt in enumerate(target):
        theta, rate = tilt_track(theta, rate, float(tgt), rate_max, acc_max, dt)
        out[k] = theta, rate
    return out


@pytest.mark.parametrize("shape", ["step", "sine"])
def test_tilt_rate_and_acceleration_limits(control: ControlParams, shape: str) -> None:
    dt = 0.001
    rate_max, acc_max = control.tilt.max_rate_rad_s, control.tilt.max_acc_rad_s2
    assert (rate_max, acc_max) == (0.1, 0.1)  # paper §3.1 perception thresholds
    t = np.arange(12_000) * dt
    if shape == "step":
        target = np.where(t >= 0.5, 0.2, 0.0)
    else:
        target = 0.15 * np.sin(2.0 * math.pi * 0.4 * t)
    out = _track(target, rate_max, acc_max, dt)
    theta, rate = out[:, 0], out[:, 1]
    drate = np.abs(np.diff(np.r_[0.0, rate]))
    print(f"tilt {shape}: max rate {np.abs(rate).max():.6f}, max rate change per step "
          f"{drate.max():.3e} (limit {acc_max * dt:.1e})")
    assert np.abs(rate).max() <= rate_max + 1e-12
    assert drate.max() <= acc_max * dt + 1e-12
    np.testing.assert_allclose(np.diff(np.r_[0.0, theta]), rate * dt, atol=1e-15)
    if shape == "step":
        # time-optimal under the limits: 1 s up to 0.1 rad/s, 1 s down, ~1 s cruise -> ~3.5 s
        k = int(np.flatnonzero(np.abs(theta - 0.2) >= 1e-9)[-1]) + 1
        print(f"tilt step: settled (1e-9) at {k * dt:.3f} s, overshoot {theta.max() - 0.2:.2e}")
        assert 3.0 < k * dt < 4.5
        # discrete-time braking overshoots by ~5e-5 rad (0.003 deg) before settling
        assert theta.max() <= 0.2 + 1e-4, "overshoot"
        assert np.all(np.abs(theta[k:] - 0.2) < 1e-9)


def test_tilt_limits_hold_in_closed_loop(plant: PlantParams) -> None:
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    ref = _pulse_reference(duration_s=12.0)
    # float64 record: the rate limit holds exactly; a float32 record's rounding (1e-8 rad)
    # divided by dt would hide it
    result = simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float64)
    dt = plant.solver.dt_s
    for idx in (D.TILT_X, D.TILT_Y):
        tilt = np.r_[0.0, result.diagnostics[:, idx]]
        rate = np.diff(tilt) / dt
        assert np.abs(rate).max() <= 0.1 + 1e-9
        assert np.abs(np.diff(np.r_[0.0, rate])).max() <= 0.1 * dt + 1e-9
    assert result.diagnostics[:, D.TILT_X].max() > 0.05, "sustained ax should tilt the cabin"


# --------------------------------------------------------------------------- washout
def _pulse_reference(duration_s: float) -> ReferenceMotion:
    """Straight line: 2 m/s^2 for 3 s (raised-cosine edges of 0.2 s), then zero."""
    return build_reference(
        name="ax-pulse", description="2 m/s^2 for 3 s, then coast", dt_s=0.001,
        duration_s=duration_s, v0_m_s=0.0, accel_knots=[(0.5, 0.2, 2.0), (3.5, 0.2, -2.0)],
        curvature=lambda s: (np.zeros_like(s), np.zeros_like(s)),
    )


@pytest.mark.parametrize(
    ("setup", "overrides"),
    [("dynCLC", {}), ("kinCLC", {}), ("kinOLC", {"mc.low_speed_m_s": 0.3})],
)
def test_washout_returns_base_toward_origin(
    plant: PlantParams, setup: str, overrides: dict[str, float]
) -> None:
    # kinOLC only with its lead (and heading hold) kept down to the crawl band: see
    # test_kinematic_open_loop_washout_limit_is_the_faded_lead for the default
    control = load_control_params(
        overrides={"washout.enabled": 1, "tilt.enabled": 0, **overrides})
    ref = _pulse_reference(duration_s=30.0)
    result = simulate(ref, SETUPS[setup], plant, control)
    assert np.all(np.isfinite(result.states))
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    steer = np.abs(result.inputs[:, U.STEER_ANGLE:U.STEER_ANGLE + 3]).max()
    print(f"washout {setup}: peak distance {dist.max():.3f} m at {np.argmax(dist) * 1e-3:.2f} s, "
          f"final {dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), max |steer demand| "
          f"{steer:.2f} rad")
    # no wind-up of the infinitely steerable wheels: less than one full turn from the start
    assert steer < 2.0 * math.pi
    # without washout the same pulse leaves the base at 6 m/s, >150 m away after 30 s
    assert dist.max() > 5.0
    assert dist[-1] < 0.2 * dist.max()


@pytest.mark.parametrize("spin_damping", [0.0, 2500.0])
def test_kinematic_open_loop_washout_limit_is_the_faded_lead(plant: PlantParams,
                                                             spin_damping: float) -> None:
    # The kinematic MC has lateral and yaw authority only through its prediction lead (at
    # speed, a wheel steered along its velocity gives no slip force). By default the lead and
    # the heading hold fade out below mc.low_speed_m_s = 2 m/s, so an open-loop base crawling
    # back under washout (<= 1 m/s) has neither: its yaw wanders, the wheels chase the
    # yaw-rate part of their velocity and wind up. With the lead kept down to the crawl band
    # the base returns (lead only: 0.9 %; with mc.low_speed_m_s = 0.3, lead and heading hold:
    # the test above), but kinOLC is then worse on every urban scenario measured (score +12
    # to +54 %, README), so the default stays. The wheel-spin damping (issue #11, default
    # 2500 N s/m) takes the 25 Hz spin ringing out of the crawl and most of the wander with it.
    # The session-6 crawl measures (the steer-lag correction and the crawl misalignment
    # bound, benchmarks/results/jolt_s6.md) act on the dynamic MC only (session 7): on the
    # kinematic MC they returned this base (final 4.4 % of the peak) but made the nine traffic
    # scenarios worse (kinOLC perception score sum 310 -> 343, sumo-right-turn jerk p99 7.4 ->
    # 20.9 m/s^3), so here the defaults are the chain without them.
    control = load_control_params(overrides={"washout.enabled": 1, "tilt.enabled": 0,
                                             "mc.spin_damping_n_s_m": spin_damping})
    result = simulate(_pulse_reference(duration_s=30.0), SETUPS["kinOLC"], plant, control)
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    steer = np.abs(result.inputs[:, U.STEER_ANGLE:U.STEER_ANGLE + 3]).max()
    psi = np.abs(result.states[:, X.PSI]).max()
    print(f"washout kinOLC (lead faded below 2 m/s, spin damping {spin_damping}): peak "
          f"{dist.max():.3f} m, final {dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), max "
          f"|steer demand| {steer:.2f} rad, max |yaw| {psi:.3f} rad")
    assert dist.max() > 5.0
    assert psi > 0.3  # the heading is not held at a crawl either way (reference yaw 0)
    if spin_damping == 0.0:
        # measured: final 6.0 m of the 12.1 m peak (50 %), yaw up to 0.72 rad, steer demand
        # up to 15.2 rad (more than two full turns)
        assert dist[-1] > 0.3 * dist.max()
        assert steer > 4.0 * math.pi
    else:
        # measured: final 1.9 m of the 12.0 m peak (16 %), yaw up to 0.59 rad, steer demand
        # up to 6.9 rad (still more than a turn: the lead is what is missing)
        assert dist[-1] < 0.25 * dist.max()
        assert 2.0 * math.pi < steer < 4.0 * math.pi


@pytest.mark.parametrize("offsets", ["tire", "removed", "feedforward"])
def test_open_loop_washout_limit_is_the_tire_offset(
    plant: PlantParams, monkeypatch: pytest.MonkeyPatch, offsets: str
) -> None:
    # dynOLC cannot wash the base out sideways: the MF 5.2 tire gives a lateral force at zero
    # slip (ply steer + conicity, PHY1/2, PVY1/2 of the .tir), 47 N per wheel at the static
    # load, 0.12 m/s^2 on the base: as large as the lateral washout demand while the base
    # crawls back (0.12-0.15 m/s^2). The paper's dynamic MC (eq. 2, c_alpha * alpha through
    # the origin) does not know it and open loop nothing corrects it. With the offsets removed
    # from the plant tire the same run returns, and so it does with the tire-offset
    # feed-forward (mc.tire_offset_feedforward, on by default since session 6): "tire" is
    # measured without it, "feedforward" at the defaults.
    if offsets == "removed":
        def no_offsets(params: PlantParams) -> TireParameters:
            return dataclasses.replace(load_plant_tire(params), PHY1=0.0, PHY2=0.0, PVY1=0.0,
                                       PVY2=0.0)
        for module in (plant_model, simulation_module, control_params_module):
            monkeypatch.setattr(module, "load_plant_tire", no_offsets)
    tire = simulation_module.load_plant_tire(plant).as_array()
    fz = MASS_KG * G / 3.0
    fy0 = mf52_forces(tire, fz, 0.0, 0.0, 0.0, 1.0)[1]
    print(f"tire offsets {offsets}: Fy(alpha = 0) {fy0:.1f} N per wheel, "
          f"{3.0 * fy0 / MASS_KG:.3f} m/s^2 on the base")
    # "tire" and "removed": every session-6 measure off (with only the feed-forward off, the
    # steer-lag correction still brings it to 2.4 of 12.1 m, 20 %)
    ff = {} if offsets == "feedforward" else {"mc.tire_offset_feedforward": 0,
                                              "mc.steer_lag_gain": 0.0,
                                              "mc.crawl_misalign_jerk_m_s3": 0.0}
    control = load_control_params(overrides={"washout.enabled": 1, "tilt.enabled": 0, **ff})
    result = simulate(_pulse_reference(duration_s=30.0), SETUPS["dynOLC"], plant, control)
    dist = np.hypot(result.states[:, X.POS_X], result.states[:, X.POS_Y])
    print(f"washout dynOLC, tire offsets {offsets}: peak {dist.max():.3f} m, final "
          f"{dist[-1]:.3f} m ({dist[-1] / dist.max():.1%}), final y "
          f"{result.states[-1, X.POS_Y]:.3f} m")
    assert dist.max() > 5.0
    if offsets == "tire":
        assert 0.1 < 3.0 * abs(fy0) / MASS_KG < 0.15
        # measured: final 3.2 m of the 12.1 m peak (27 %), 2.9 m of it sideways
        assert dist[-1] > 0.2 * dist.max()
        assert abs(result.states[-1, X.POS_Y]) > 0.8 * dist[-1]
    elif offsets == "removed":
        assert fy0 == 0.0
        # measured: 0.01 m (0.1 %)
        assert dist[-1] < 0.02 * dist.max()
    else:
        assert 0.1 < 3.0 * abs(fy0) / MASS_KG < 0.15  # the offsets are in the tire
        # measured: 0.014 m (0.1 %) with the feed-forward
        assert dist[-1] < 0.02 * dist.max()
