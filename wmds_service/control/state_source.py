"""State source of motion control and washout (paper §4.2): where the platform's motion comes
from.

``calculated`` integrates the IMU from the known initial state (the paper's toolchain; §4.2
suspects it for kinOLC's drift), ``observer`` is a Kalman filter on the IMU and the wheel
encoders (:mod:`wmds_service.control.observer`), ``ideal`` reads the plant's true state.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import X, Y
from wmds_service.control.layout import CS, C, StateSource
from wmds_service.control.observer import observer_step

FloatArray = NDArray[np.float64]


@inline_kernel
def estimate_state(
    cs: FloatArray, cs_new: FloatArray, y_meas: FloatArray, x_true: FloatArray, c: FloatArray,
    work: FloatArray,
) -> tuple[float, float, float, float, float, float]:
    """The platform's motion for this step: (psi [rad], vx, vy [m/s], px, py [m], yaw rate
    [rad/s]), velocity and position in the earth frame.

    The calculated estimate (the IMU sample ``y_meas`` of the previous step integrated
    semi-implicitly, like the plant) is always advanced in ``cs_new``, so a switch of source
    never meets a stale integrator; ``c[C.STATE_SRC]`` picks what is returned. ``work`` is
    the observer's scratch (:data:`wmds_service.control.observer.OBSERVER_WORK`).
    """
    dt = c[C.DT]
    psi = cs[CS.PSI_EST]
    cp = math.cos(psi)
    sp = math.sin(psi)
    axm = y_meas[Y.IMU_AX]
    aym = y_meas[Y.IMU_AY]
    vx_e = cs[CS.VX_EST] + (cp * axm - sp * aym) * dt
    vy_e = cs[CS.VY_EST] + (sp * axm + cp * aym) * dt
    r = y_meas[Y.IMU_YAW_RATE] + y_meas[Y.IMU_YAW_ACC] * dt
    psi_new = psi + r * dt
    px_e = cs[CS.PX_EST] + vx_e * dt
    py_e = cs[CS.PY_EST] + vy_e * dt
    cs_new[CS.PSI_EST] = psi_new
    cs_new[CS.VX_EST] = vx_e
    cs_new[CS.VY_EST] = vy_e
    cs_new[CS.PX_EST] = px_e
    cs_new[CS.PY_EST] = py_e
    source = int(c[C.STATE_SRC])
    if source == StateSource.OBSERVER:
        return observer_step(cs, cs_new, y_meas, c, work)
    if source == StateSource.IDEAL:
        return (x_true[X.PSI], x_true[X.VEL_X], x_true[X.VEL_Y], x_true[X.POS_X],
                x_true[X.POS_Y], x_true[X.YAW_RATE])
    return psi_new, vx_e, vy_e, px_e, py_e, r
