"""The closed loop: reference -> MCA -> (PI) -> MC -> plant, one compiled loop over steps.

``controller_step`` is the whole controller for one step, a chain of one kernel per block of
the paper: state source (:mod:`.state_source`) -> MCA (:func:`.cueing.mca_step`, §3.1) ->
yaw-orientation feedback and PI disturbance rejection (:mod:`.feedback`, §3.4.1, §3.4.3) ->
full-scale guard -> motion control (:func:`.motion_control.motion_control_step`, §3.2,
eq. 1-8). ``run_chunk`` advances controller and plant over a range of steps, recording every
step into preallocated arrays, so the caller can hand finished chunks to live consumers.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.layout import U, X, Y
from plant.model import PLANT_WORK, plant_step
from wmds_service.control.cueing import mca_step
from wmds_service.control.feedback import full_scale_guard, pi_rejection, yaw_demand
from wmds_service.control.layout import CS, REF, WS, C, D
from wmds_service.control.motion_control import MW, motion_control_step, smoothstep
from wmds_service.control.observer import OBSERVER_WORK, initial_observer_state
from wmds_service.control.state_source import estimate_state

FloatArray = NDArray[np.float64]


class CW(IntEnum):
    """Scratch layout of :func:`controller_step`."""

    MC = 0  # motion control's scratch (MW.N)
    OBSERVER = MW.N  # the observer's scratch
    N = MW.N + OBSERVER_WORK


class LW(IntEnum):
    """Scratch layout of :func:`run_chunk`."""

    CONTROLLER = 0  # the controller's scratch (CW.N)
    PLANT = CW.N  # the plant's scratch (PLANT_WORK)
    INPUTS = PLANT + PLANT_WORK  # this step's plant inputs (U.N)
    DIAG = INPUTS + U.N  # this step's controller diagnostics (D.N)
    N = DIAG + D.N


def initial_controller_state(x0: FloatArray, c: FloatArray) -> FloatArray:
    """Controller state that starts from the plant's known initial state (``c`` the control
    vector).

    The estimators integrate the previous step's IMU sample, so they start one step back:
    their first update lands exactly on ``x0``.
    """
    dt = c[C.DT]
    cs = np.zeros(CS.N)
    initial_observer_state(cs, x0, dt, c[C.OBS_ACC_BIAS0], c[C.OBS_GYRO_BIAS0])
    cs[CS.PSI_EST] = x0[X.PSI] - x0[X.YAW_RATE] * dt
    cs[CS.VX_EST] = x0[X.VEL_X]
    cs[CS.VY_EST] = x0[X.VEL_Y]
    cs[CS.PX_EST] = x0[X.POS_X] - x0[X.VEL_X] * dt
    cs[CS.PY_EST] = x0[X.POS_Y] - x0[X.VEL_Y] * dt
    for i in range(3):
        cs[CS.WHEEL + i * WS.N + WS.DELTA_DEM] = x0[X.DELTA + i]
    return cs


def initial_outputs(x0: FloatArray) -> FloatArray:
    """Plant outputs "before step 0": at rest in acceleration, encoders at x0."""
    y = np.zeros(Y.N)
    y[Y.IMU_YAW_RATE] = x0[X.YAW_RATE]
    for i in range(3):
        y[Y.STEER_ANGLE + i] = x0[X.DELTA + i]
        y[Y.WHEEL_SPEED + i] = x0[X.OMEGA + i]
    return y


@kernel
def controller_step(
    cs: FloatArray, y_meas: FloatArray, x_true: FloatArray, ref: FloatArray, c: FloatArray,
    tp: FloatArray, u: FloatArray, cs_new: FloatArray, d: FloatArray, work: FloatArray,
) -> None:
    """One controller step.

    Parameters
    ----------
    cs : (CS.N,) controller state; ``cs_new`` receives the next one
    y_meas : (Y.N,) the latest plant outputs (sensors of the previous step)
    x_true : (X.N,) the plant's true state (used only by the ``ideal`` state source)
    ref : (REF.N,) reference vehicle sample
    c : (C.N,) control parameter vector
    tp : the tire coefficient vector (the MF slip model of the dynamic MC uses it)
    u : (U.N,) receives the hub torque and steer angle demands
    d : (D.N,) receives diagnostics
    work : (CW.N,) scratch
    """
    for j in range(CS.N):
        cs_new[j] = cs[j]
    psi, vx_e, vy_e, px_e, py_e, r = estimate_state(
        cs, cs_new, y_meas, x_true, c, work[CW.OBSERVER:CW.N])
    cpn = math.cos(psi)
    spn = math.sin(psi)
    vxb = cpn * vx_e + spn * vy_e  # platform frame
    vyb = -spn * vx_e + cpn * vy_e
    ax_dem, ay_dem, tx, ty = mca_step(cs, cs_new, ref, c, px_e, py_e, vx_e, vy_e, cpn, spn)
    speed = math.hypot(vxb, vyb)
    fade = smoothstep(speed / c[C.V_LOW])  # the low-speed band of the feedback
    # the model-predictive MCA plans with the platform heading on the vehicle's at every
    # speed (its rotation R(-psi_k), mpc.py): its yaw feedback does not fade at a crawl
    # speed (its rotation R(-psi_k), mpc.py): its yaw feedback does not fade at a crawl, and
    # the PI re-alignment gate (issue #11) stays off under its jerk-bounded plan
    mpc_step = c[C.MCA_MODE] != 0.0 and ref[REF.MPC_ON] != 0.0
    yaw_fade = 1.0 if mpc_step else fade
    yaw_dem = yaw_demand(ref, c, psi, r, yaw_fade)
    ax_cmd = ax_dem
    ay_cmd = ay_dem
    yaw_cmd = yaw_dem
    if c[C.CLOSED] != 0.0:
        ax_cmd, ay_cmd, yaw_cmd = pi_rejection(cs, cs_new, y_meas, c, speed, ax_dem, ay_dem,
                                               yaw_dem, not mpc_step)
    cs_new[CS.AX_DEM_PREV] = ax_dem
    cs_new[CS.AY_DEM_PREV] = ay_dem
    cs_new[CS.YAW_DEM_PREV] = yaw_dem
    if c[C.FULL_SCALE] != 0.0:
        ax_cmd, ay_cmd = full_scale_guard(ref, c, vxb, vyb, ax_cmd, ay_cmd)
    util = motion_control_step(cs, cs_new, c, tp, ax_cmd, ay_cmd, yaw_cmd, vxb, vyb, speed, r,
                               fade, y_meas, u, d, work[CW.MC:CW.OBSERVER])
    d[D.AX_DEM] = ax_dem
    d[D.AY_DEM] = ay_dem
    d[D.YAW_ACC_DEM] = yaw_dem
    d[D.AX_CMD] = ax_cmd
    d[D.AY_CMD] = ay_cmd
    d[D.YAW_ACC_CMD] = yaw_cmd
    d[D.TILT_X] = tx
    d[D.TILT_Y] = ty
    d[D.UTIL_MAX] = util
    d[D.VX_EST] = vx_e
    d[D.VY_EST] = vy_e
    d[D.PSI_EST] = psi


@kernel
def run_chunk(
    k0: int, k1: int, refs: FloatArray, noise: FloatArray, pp: FloatArray, tp: FloatArray,
    c: FloatArray, xw: FloatArray, css: FloatArray, y_last: FloatArray, work: FloatArray,
    xs: NDArray[np.floating], ys: NDArray[np.floating], us: NDArray[np.floating],
    ds: NDArray[np.floating],
) -> None:
    """Advance steps k0..k1-1 and record each step.

    The loop runs in float64 on its own working arrays: ``xw`` (2, X.N) the plant state and
    ``css`` (2, CS.N) the controller state, both two-row ping-pong buffers (row k % 2 is
    step k's), ``y_last`` (Y.N,) the latest plant outputs (before step k0; updated) and
    ``work`` (LW.N,) scratch. ``noise`` has one row per step, or a single row
    used for every step (exact sensors). The records ``xs`` (n+1 rows, row 0 = the initial
    state), ``ys``, ``us``, ``ds`` (n rows) may have a narrower float type than the loop:
    they receive copies, so their precision never feeds back into the run.
    """
    one_noise_row = noise.shape[0] == 1
    u = work[LW.INPUTS:LW.INPUTS + U.N]  # this step's inputs and diagnostics
    d = work[LW.DIAG:LW.N]
    controller_work = work[LW.CONTROLLER:LW.PLANT]
    plant_work = work[LW.PLANT:LW.INPUTS]
    for k in range(k0, k1):
        x = xw[k % 2]
        x_next = xw[(k + 1) % 2]
        controller_step(css[k % 2], y_last, x, refs[k], c, tp, u, css[(k + 1) % 2], d,
                        controller_work)
        plant_step(x, u, noise[0] if one_noise_row else noise[k], pp, tp, x_next, y_last,
                   plant_work)
        for j in range(X.N):
            xs[k + 1, j] = x_next[j]
        for j in range(Y.N):
            ys[k, j] = y_last[j]
        for j in range(U.N):
            us[k, j] = u[j]
        for j in range(D.N):
            ds[k, j] = d[j]
