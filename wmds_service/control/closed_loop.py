"""The closed loop: reference -> MCA -> (PI) -> MC -> plant, one compiled loop over steps.

``controller_step`` is the whole controller for one step (pure: reads arrays, writes its
outputs). ``run_chunk`` advances controller and plant over a range of steps, recording every
step into preallocated arrays, so the caller can hand finished chunks to live consumers.

PI disturbance rejection (paper §3.4.3, Fig. 8): the error between the previous step's MCA
demand and the latest IMU sample (the measurement that belongs to it) is integrated; the
command to MC is demand + Kp e + integral. Open-loop setups use only the yaw orientation.
State source for MC and washout: ``calculated`` integrates the IMU from the known initial
state (the paper's toolchain, §4.2 suspects it for kinOLC's drift); ``observer`` is a Kalman
filter on the IMU and the wheel encoders (:mod:`wmds_service.control.observer`); ``ideal``
reads the plant's true state.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.layout import U, X, Y
from plant.model import plant_step
from plant.smooth import smooth_sign
from wmds_service.control.allocation import distribute_forces, wheel_loads
from wmds_service.control.cueing import tilt_target, tilt_track, washout_accel
from wmds_service.control.layout import CS, REF, C, D
from wmds_service.control.motion_control import smoothstep, wheel_command
from wmds_service.control.observer import OBSERVER_WORK, initial_observer_state, observer_step

FloatArray = NDArray[np.float64]
STANDSTILL_LEAK_S = 0.5  # s, integrator leak time constant at standstill
RR_SPEED_SCALE_M_S = 0.1  # tanh width of the rolling-resistance feed-forward
MC_WORK = 100  # scratch floats of motion control (allocation, wheel loads, forces)
CONTROLLER_WORK = MC_WORK + OBSERVER_WORK  # scratch of one controller step (no heap per step)
LOOP_WORK = CONTROLLER_WORK + U.N + D.N  # run_chunk: the controller's scratch, inputs, diagnostics
STOP_HOLD_GAIN_1_S = 2.0  # full scale: velocity feedback while the vehicle stands still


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
        cs[CS.DELTA_DEM + i] = x0[X.DELTA + i]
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
    work : (CONTROLLER_WORK,) scratch
    """
    dt = c[C.DT]
    g = c[C.G]
    for j in range(CS.N):
        cs_new[j] = cs[j]

    # ---- state source: calculated from the IMU (semi-implicit, like the plant), the
    # observer, or ideal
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
    if c[C.STATE_SRC] > 1.5:
        psi_new, vx_e, vy_e, px_e, py_e, r = observer_step(cs, cs_new, y_meas, c,
                                                           work[MC_WORK:CONTROLLER_WORK])
    elif c[C.STATE_SRC] > 0.5:
        psi_new = x_true[X.PSI]
        vx_e = x_true[X.VEL_X]
        vy_e = x_true[X.VEL_Y]
        r = x_true[X.YAW_RATE]
        px_e = x_true[X.POS_X]
        py_e = x_true[X.POS_Y]
    cpn = math.cos(psi_new)
    spn = math.sin(psi_new)
    vxb = cpn * vx_e + spn * vy_e
    vyb = -spn * vx_e + cpn * vy_e

    # ---- MCA: tilt coordination, washout, full yaw (paper §3.1)
    ax_ref = ref[REF.AX]
    ay_ref = ref[REF.AY]
    tx = cs[CS.TILT_X]
    ty = cs[CS.TILT_Y]
    if c[C.TC_ON] > 0.5:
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
    if c[C.WO_ON] > 0.5:
        wxb, wyb = washout_accel(px_e, py_e, vx_e, vy_e, cpn, spn, c[C.WO_KV], c[C.WO_KD])
        ax_dem += wxb
        ay_dem += wyb
    # full yaw (paper §3.1) with yaw-orientation feedback, the one feedback the open-loop
    # setups have (paper §3.4.1): heading and yaw rate follow the vehicle's. It fades out at
    # standstill, where turning the base in place would only give false yaw cues.
    speed = math.hypot(vxb, vyb)
    fade = smoothstep(speed / c[C.V_LOW])
    yaw_dem = ref[REF.YAW_ACC] + fade * (c[C.YAW_KP] * (ref[REF.YAW] - psi_new) + c[C.YAW_KD] * (
        ref[REF.YAW_RATE] - r))

    # ---- PI disturbance rejection on the measured accelerations (CLC setups)
    ax_cmd = ax_dem
    ay_cmd = ay_dem
    yaw_cmd = yaw_dem
    if c[C.CLOSED] > 0.5:
        ex = cs[CS.AX_DEM_PREV] - y_meas[Y.IMU_AX]
        ey = cs[CS.AY_DEM_PREV] - y_meas[Y.IMU_AY]
        ez = cs[CS.YAW_DEM_PREV] - y_meas[Y.IMU_YAW_ACC]
        lim_a = c[C.ILIM_A]
        lim_z = c[C.ILIM_YAW]
        # near standstill the base has no lateral authority (no slip without motion): the
        # integrators then leak instead of winding up
        leak = 1.0
        if speed < c[C.V_LOW]:
            leak = 1.0 - dt / STANDSTILL_LEAK_S * (1.0 - speed / c[C.V_LOW])
        # the tire forces follow the demand with the relaxation lag sigma / v: below
        # ki_full_speed the ax, ay integral gains scale with speed (constant phase margin).
        # With washout only: there the base crawls under the vehicle's full demand; full-
        # scale runs (paper §4) keep the paper's constant gains.
        ks = 1.0
        if c[C.WO_ON] > 0.5 and speed < c[C.KI_V_FULL]:
            ks = speed / c[C.KI_V_FULL]
        ix = min(max(leak * cs[CS.I_AX] + ks * c[C.KI_AX] * ex * dt, -lim_a), lim_a)
        iy = min(max(leak * cs[CS.I_AY] + ks * c[C.KI_AY] * ey * dt, -lim_a), lim_a)
        iz = min(max(leak * cs[CS.I_YAW] + c[C.KI_YAW] * ez * dt, -lim_z), lim_z)
        cs_new[CS.I_AX] = ix
        cs_new[CS.I_AY] = iy
        cs_new[CS.I_YAW] = iz
        ax_cmd += c[C.KP_AX] * ex + ix
        ay_cmd += c[C.KP_AY] * ey + iy
        yaw_cmd += c[C.KP_YAW] * ez + iz
    cs_new[CS.AX_DEM_PREV] = ax_dem
    cs_new[CS.AY_DEM_PREV] = ay_dem
    cs_new[CS.YAW_DEM_PREV] = yaw_dem

    # ---- full scale: braking to a stop ends at standstill, it does not reverse the base;
    # while the vehicle stands, the base is held (velocity feedback fading in below v_stop)
    if c[C.FULL_SCALE] > 0.5:
        vstop = c[C.V_STOP]
        if ref[REF.SPEED] >= 0.0 and ax_cmd < 0.0 and vxb < vstop:
            ax_cmd *= max(0.0, vxb) / vstop
        elif ref[REF.SPEED] < 0.0 and ax_cmd > 0.0 and vxb > -vstop:
            ax_cmd *= max(0.0, -vxb) / vstop
        hold = 1.0 - abs(ref[REF.SPEED]) / vstop
        if hold > 0.0:
            ax_cmd -= STOP_HOLD_GAIN_1_S * hold * vxb
            ay_cmd -= STOP_HOLD_GAIN_1_S * hold * vyb

    # ---- MC: force/moment demand, Newton wheel loads, equal-utilisation distribution
    m = c[C.MASS]
    fz = work[85:88]
    wheel_loads(ax_cmd, ay_cmd, m, g, c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], fz)
    f = work[88:94]
    weights = work[94:97]
    nu = work[97:100]
    for i in range(3):
        weights[i] = cs[CS.ALLOC_W + i]
        nu[i] = cs[CS.ALLOC_NU + i]
    util = distribute_forces(
        m * ax_cmd, m * ay_cmd, c[C.IZZ] * yaw_cmd, fz, c[C.WHEEL_X:C.WHEEL_X + 3],
        c[C.WHEEL_Y:C.WHEEL_Y + 3], int(c[C.ALLOC_IT]), c[C.MU_LIM], f, weights, work, nu)
    for i in range(3):
        cs_new[CS.ALLOC_W + i] = weights[i]
        cs_new[CS.ALLOC_NU + i] = nu[i]
    # kinematic MC: the wheels are oriented along their predicted motion (paper §3.2, Fig. 6),
    # the velocity the commanded accelerations give after the horizon tau (platform frame:
    # dv_b/dt = a_b - omega x v_b). The dynamic MC steers from the present velocity and
    # provides the lateral force by its explicit slip angle instead (eq. 8).
    tau = c[C.T_PRED] * fade if c[C.DYNAMIC] < 0.5 else 0.0
    # only the part of the acceleration normal to the path turns the velocity; the tangential
    # part would flip the predicted heading when braking at low speed
    axv = ax_cmd + r * vyb
    ayv = ay_cmd - r * vxb
    if speed > 1e-9:
        ex_ = vxb / speed
        ey_ = vyb / speed
        at = axv * ex_ + ayv * ey_
        axv -= at * ex_
        ayv -= at * ey_
    vxp = vxb + tau * axv
    vyp = vyb + tau * ayv
    rp = r + tau * yaw_cmd
    for i in range(3):
        wx = c[C.WHEEL_X + i]
        wy = c[C.WHEEL_Y + i]
        vwx = vxp - rp * wy
        vwy = vyp + rp * wx
        delta_dem, torque, alpha, kappa = wheel_command(
            vwx, vwy, f[2 * i], f[2 * i + 1], cs[CS.DELTA_DEM + i], c[C.DYNAMIC],
            c[C.C_ALPHA], c[C.V_STAND], c[C.F_HOLD], c[C.R_WHEEL], c[C.ROOT_TOL],
            int(c[C.ROOT_MODE]), c[C.ROOT_STEP], cs[CS.ALPHA_PREV + i], int(c[C.SLIP_MODEL]),
            tp, fz[i], cs[CS.KAPPA_PREV + i], cs_new[CS.MF_JAC + 4 * i:CS.MF_JAC + 4 * i + 4])
        cs_new[CS.ALPHA_PREV + i] = alpha
        cs_new[CS.KAPPA_PREV + i] = kappa
        # rolling-resistance feed-forward on eq. (1): My = R0 Fz QSY1 against the rolling
        # direction of the wheel along its steer direction (smooth through standstill)
        v_roll = math.cos(delta_dem) * vwx + math.sin(delta_dem) * vwy
        torque += c[C.RR_COEF] * fz[i] * smooth_sign(v_roll / RR_SPEED_SCALE_M_S)
        # wheel-spin damping: the spin / tread mode (~25 Hz) is damped by the tire only
        # through |v| / sigma; below spin_damping_speed the drive adds a damping torque on
        # the measured slip velocity (encoder x loaded radius - present rolling speed)
        if c[C.SPIN_DAMP] > 0.0 and c[C.WO_ON] > 0.5:  # washout runs only, as the PI schedule
            dm = y_meas[Y.STEER_ANGLE + i]
            v_now = math.cos(dm) * (vxb - r * wy) + math.sin(dm) * (vyb + r * wx)
            w_sd = 1.0 - smoothstep(abs(v_now) / c[C.SPIN_DAMP_V])
            r_l = c[C.R0_TIRE] - fz[i] / c[C.K_TIRE]
            torque -= c[C.SPIN_DAMP] * w_sd * r_l * (y_meas[Y.WHEEL_SPEED + i] * r_l - v_now)
        u[i] = torque
        u[3 + i] = delta_dem
        cs_new[CS.DELTA_DEM + i] = delta_dem
        d[D.SLIP_DEM + i] = alpha
        d[D.FZ_EST + i] = fz[i]
        d[D.F_DEM + i] = math.hypot(f[2 * i], f[2 * i + 1])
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
    d[D.PSI_EST] = psi_new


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
    ``work`` (LOOP_WORK,) scratch. ``noise`` has one row per step, or a single row
    used for every step (exact sensors). The records ``xs`` (n+1 rows, row 0 = the initial
    state), ``ys``, ``us``, ``ds`` (n rows) may have a narrower float type than the loop:
    they receive copies, so their precision never feeds back into the run.
    """
    one_noise_row = noise.shape[0] == 1
    u = work[CONTROLLER_WORK:CONTROLLER_WORK + U.N]  # this step's inputs and diagnostics
    d = work[CONTROLLER_WORK + U.N:LOOP_WORK]
    for k in range(k0, k1):
        x = xw[k % 2]
        x_next = xw[(k + 1) % 2]
        controller_step(css[k % 2], y_last, x, refs[k], c, tp, u, css[(k + 1) % 2], d, work)
        plant_step(x, u, noise[0] if one_noise_row else noise[k], pp, tp, x_next, y_last)
        for j in range(X.N):
            xs[k + 1, j] = x_next[j]
        for j in range(Y.N):
            ys[k, j] = y_last[j]
        for j in range(U.N):
            us[k, j] = u[j]
        for j in range(D.N):
            ds[k, j] = d[j]
