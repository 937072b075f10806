"""The tire-offset feed-forward of the linear dynamic MC (``mc.tire_offset_feedforward``,
issue #11 session 6): the plant tire gives a lateral force at zero slip (ply steer and
conicity), which the linear ``c_alpha * alpha`` of eq. (4) leaves out.

Reference: the plant's own tire (Magic Formula, :func:`plant.tire.tire_forces`) at the steady
transient slip the steer command leaves, ``vcy / |vcx|`` from the wheel velocity and the steer
angle as the plant computes them (``plant.model.plant_step``), rolling forward and backward.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.params import ParameterError, PlantParams
from plant.plant_tire import load_plant_tire
from plant.tire import tire_forces
from plant.tire.evaluate import tire_cornering_stiffness
from wmds_service.control.layout import WS, C
from wmds_service.control.motion_control import tire_offset_slip, wheel_command
from wmds_service.control.params import SETUPS, build_control_vector, load_control_params


def _command(ff: int, vx: float, vy: float, fx: float, fy: float) -> tuple[float, float]:
    """(steer demand [rad], steady wheel-frame lateral tire force [N]) of one wheel rolling at
    (vx, vy) [m/s] with demand (fx, fy) [N], steer angle already on the velocity line."""
    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    fz = plant.static_wheel_load_n
    control = load_control_params(overrides={"mc.tire_offset_feedforward": ff})
    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    c[C.C_ALPHA] = tire_cornering_stiffness(tp, fz)  # the tire's own: the reference is exact
    theta = math.atan2(vy, vx)
    if abs(theta) > 0.5 * math.pi:  # rolling backward: the wheel stays on this side
        theta -= math.copysign(math.pi, theta)
    ws = np.zeros(WS.N)
    ws[WS.DELTA_DEM] = theta
    ws_new = ws.copy()
    delta, _, _, _ = wheel_command(c, tp, vx, vy, fx, fy, fz, ws, ws_new)
    vcx = math.cos(delta) * vx + math.sin(delta) * vy
    vcy = -math.sin(delta) * vx + math.cos(delta) * vy
    _, fy_tire, _ = tire_forces(tp, fz, 0.0, vcy / abs(vcx), 0.0, abs(vcx))
    return delta, fy_tire


@pytest.mark.parametrize("vx, vy", [(1.0, 0.0), (-1.0, 0.0), (1.2, 0.4), (-1.2, 0.4),
                                    (-0.9, -0.5)])
@pytest.mark.parametrize("demand", [(0.0, 0.0), (0.0, 300.0), (250.0, -180.0)])
def test_tire_offset_feedforward_gives_the_demanded_lateral_force(
    vx: float, vy: float, demand: tuple[float, float]
) -> None:
    """With the feed-forward the tire's steady lateral force is the demand's component normal
    to the wheel, rolling forward and backward; without it the zero-slip force (+47 N on
    the default tire at the static load) is added to it."""
    plant = PlantParams()
    fy0 = tire_forces(load_plant_tire(plant).as_array(), plant.static_wheel_load_n,
                      0.0, 0.0, 0.0, 1.0)[1]
    assert 40.0 < fy0 < 55.0  # the tire's ply steer / conicity force the test is about
    errors = {}
    for ff in (0, 1):
        delta, fy_tire = _command(ff, vx, vy, *demand)
        normal = -math.sin(delta) * demand[0] + math.cos(delta) * demand[1]
        errors[ff] = fy_tire - normal
    print(f"v ({vx}, {vy}), demand {demand}: lateral force error off {errors[0]:+.3f} N, "
          f"on {errors[1]:+.4f} N")
    # off: the zero-slip force is left in (to the tire's curvature at these slips)
    assert errors[0] == pytest.approx(fy0, rel=0.05)
    # on: gone but for the tire's curvature between the slips (all below 6 mrad) and the
    # demand's normal component moving with the shift that eq. (8) is not re-solved for
    # (|F| x 0.7 mrad, 0.2 N here); measured 0.02-0.9 N
    assert abs(errors[1]) < 0.025 * fy0


def test_tire_offset_slip_is_the_free_rolling_slip_angle() -> None:
    """The shift is the slip angle at which the tire gives no lateral force (the plant's
    free-rolling equilibrium, ``plant.model.free_rolling_slips``), turned to the MC's sign:
    counter-clockwise from the velocity rolling backward, clockwise rolling forward."""
    from plant.model import free_rolling_slips

    plant = PlantParams()
    tp = load_plant_tire(plant).as_array()
    for fz in (2000.0, plant.static_wheel_load_n, 6000.0):
        c_alpha = tire_cornering_stiffness(tp, fz)
        _, alpha0 = free_rolling_slips(tp, fz, 1.0)
        fwd = tire_offset_slip(tp, c_alpha, fz, 1.0, 1.0)
        bwd = tire_offset_slip(tp, c_alpha, fz, 1.0, -1.0)
        assert bwd == -fwd
        # linear shift vs the MF's exact root: equal to the curvature (< 1 %)
        assert bwd == pytest.approx(alpha0, rel=0.01)
    assert tire_offset_slip(tp, 67_000.0, 3900.0, 0.0, 1.0) == 0.0  # at rest: nothing


def test_tire_offset_feedforward_off_by_default_and_checked() -> None:
    plant = PlantParams()
    assert load_control_params().mc.tire_offset_feedforward == 0
    c = build_control_vector(load_control_params(), plant, SETUPS["dynCLC"], full_scale=False)
    assert c[C.TIRE_OFFSET_FF] == 0.0
    on = load_control_params(overrides={"mc.tire_offset_feedforward": 1})
    assert build_control_vector(on, plant, SETUPS["dynCLC"], full_scale=False)[
        C.TIRE_OFFSET_FF] == 1.0
    with pytest.raises(ParameterError, match="mc.tire_offset_feedforward"):
        load_control_params(overrides={"mc.tire_offset_feedforward": 2})
