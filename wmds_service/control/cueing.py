"""Motion cueing algorithm (paper §3.1, Fig. 3): tilt coordination, washout, full yaw.

The vehicle's translational acceleration is rendered partly by tilting the cabin (the
gravity component g·sin(theta) in the cabin frame) and the rest by translating the base.
The tilt follows its target asin(a/g) as fast as the perception thresholds allow: a
time-optimal tracker bounded in rate and acceleration (0.1 rad/s, 0.1 rad/s², paper §3.1).
Washout adds -(v/tau_v + d/tau_d²) of the measured/estimated base motion so the base returns
to the middle of its workspace. Yaw acceleration is passed through in full.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from wmds_service.control.layout import CS, REF, C

FloatArray = NDArray[np.float64]


@inline_kernel
def tilt_track(
    theta: float, rate: float, target: float, rate_max: float, acc_max: float, dt: float
) -> tuple[float, float]:
    """One step of a rate- and acceleration-limited tracker of ``target`` [rad].

    The desired rate is the fastest that can still stop at the target under ``acc_max``
    (sqrt(2 a |e|)), capped by ``rate_max``; the rate moves toward it by at most
    ``acc_max * dt``. Returns (theta, rate) after the step; |rate| <= rate_max and
    |d rate / dt| <= acc_max hold exactly.
    """
    err = target - theta
    v_stop = math.sqrt(2.0 * acc_max * abs(err))
    # inside one step of the target, settle linearly instead of overshooting
    v_lin = abs(err) / dt
    v_des = min(rate_max, v_stop, v_lin)
    v_des = math.copysign(v_des, err)
    dv = v_des - rate
    dv_max = acc_max * dt
    if dv > dv_max:
        dv = dv_max
    elif dv < -dv_max:
        dv = -dv_max
    rate_new = rate + dv
    if rate_new > rate_max:
        rate_new = rate_max
    elif rate_new < -rate_max:
        rate_new = -rate_max
    return theta + rate_new * dt, rate_new


@inline_kernel
def tilt_target(accel: float, g: float, max_angle: float) -> float:
    """Tilt angle whose gravity component renders ``accel`` [m/s²], within ``max_angle``."""
    s = accel / g
    smax = math.sin(max_angle)
    if s > smax:
        s = smax
    elif s < -smax:
        s = -smax
    return math.asin(s)


@inline_kernel
def washout_accel(
    px: float, py: float, vx: float, vy: float, cos_psi: float, sin_psi: float, kv: float,
    kd: float,
) -> tuple[float, float]:
    """Washout acceleration in the platform frame (heading psi given by its cosine and
    sine) from the earth-frame displacement and velocity."""
    ax_e = -(kv * vx + kd * px)
    ay_e = -(kv * vy + kd * py)
    return cos_psi * ax_e + sin_psi * ay_e, -sin_psi * ax_e + cos_psi * ay_e


@inline_kernel
def mpc_demand(
    cs_new: FloatArray, ref: FloatArray, cos_psi: float, sin_psi: float,
) -> tuple[float, float, float, float]:
    """The model-predictive MCA's demand for one step, read from the reference row (filled
    between chunks by :mod:`wmds_service.control.mpc`): its earth-frame CG acceleration turned
    into the platform frame at the estimated heading (given by its cosine and sine), and its
    tilt angles and rates, which become the controller's tilt state (so a fall back to the
    classical tracker continues from them). Returns as :func:`mca_step`."""
    ax_e = ref[REF.MPC_AX_E]
    ay_e = ref[REF.MPC_AY_E]
    tx = ref[REF.MPC_TILT_X]
    ty = ref[REF.MPC_TILT_Y]
    cs_new[CS.TILT_X] = tx
    cs_new[CS.TILT_X_RATE] = ref[REF.MPC_TILT_X_RATE]
    cs_new[CS.TILT_Y] = ty
    cs_new[CS.TILT_Y_RATE] = ref[REF.MPC_TILT_Y_RATE]
    return cos_psi * ax_e + sin_psi * ay_e, -sin_psi * ax_e + cos_psi * ay_e, tx, ty


@inline_kernel
def mca_step(
    cs: FloatArray, cs_new: FloatArray, ref: FloatArray, c: FloatArray, px: float, py: float,
    vx: float, vy: float, cos_psi: float, sin_psi: float,
) -> tuple[float, float, float, float]:
    """The MCA's translational demand for one step (paper §3.1, Fig. 3).

    Tilt coordination (when ``c[C.TC_ON]``) moves the tilt angles in ``cs_new`` toward the
    reference's sustained acceleration; their gravity component is taken off the demand.
    Washout (``c[C.WO_ON]``) adds the feedback of the estimated earth-frame displacement
    (``px, py``) and velocity (``vx, vy``), the platform heading given by its cosine and sine.
    Returns (ax demand, ay demand [m/s², platform frame], tilt x, tilt y [rad]).

    With ``c[C.MCA_MODE]`` model-predictive and this step's ``ref[REF.MPC_ON]`` set, the
    demand is the MPC's instead (:func:`mpc_demand`).
    """
    if c[C.MCA_MODE] != 0.0 and ref[REF.MPC_ON] != 0.0:
        return mpc_demand(cs_new, ref, cos_psi, sin_psi)
    dt = c[C.DT]
    g = c[C.G]
    ax_ref = ref[REF.AX]
    ay_ref = ref[REF.AY]
    tx = cs[CS.TILT_X]
    ty = cs[CS.TILT_Y]
    if c[C.TC_ON] != 0.0:
        tx, txr = tilt_track(tx, cs[CS.TILT_X_RATE], tilt_target(ax_ref, g, c[C.TC_MAX]),
                             c[C.TC_RATE], c[C.TC_ACC], dt)
        ty, tyr = tilt_track(ty, cs[CS.TILT_Y_RATE], tilt_target(ay_ref, g, c[C.TC_MAX]),
                             c[C.TC_RATE], c[C.TC_ACC], dt)
        cs_new[CS.TILT_X] = tx
        cs_new[CS.TILT_X_RATE] = txr
        cs_new[CS.TILT_Y] = ty
        cs_new[CS.TILT_Y_RATE] = tyr
    ax_dem = ax_ref - g * math.sin(tx)
    ay_dem = ay_ref - g * math.sin(ty)
    if c[C.WO_ON] != 0.0:
        wxb, wyb = washout_accel(px, py, vx, vy, cos_psi, sin_psi, c[C.WO_KV], c[C.WO_KD])
        ax_dem += wxb
        ay_dem += wyb
    return ax_dem, ay_dem, tx, ty
