"""The feedback around the MCA demand: yaw orientation (all setups, paper §3.4.1), PI
disturbance rejection (closed-loop setups, paper §3.4.3, Fig. 8) and the full-scale guard.

PI: the error between the previous step's MCA demand and the latest IMU sample (the
measurement that belongs to it) is integrated; the command to MC is demand + Kp e + integral.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import Y
from wmds_service.control.layout import CS, REF, C

FloatArray = NDArray[np.float64]
STANDSTILL_LEAK_S = 0.5  # s, integrator leak time constant at standstill
STOP_HOLD_GAIN_1_S = 2.0  # full scale: velocity feedback while the vehicle stands still


@inline_kernel
def yaw_demand(ref: FloatArray, c: FloatArray, psi: float, yaw_rate: float,
               fade: float) -> float:
    """Full yaw (paper §3.1) with yaw-orientation feedback, the one feedback the open-loop
    setups have (paper §3.4.1): the platform heading ``psi`` and ``yaw_rate`` follow the
    vehicle's. ``fade`` (0 at standstill, 1 from ``mc.low_speed_m_s``) takes the feedback out
    at standstill, where turning the base in place would only give false yaw cues.
    Returns the yaw acceleration demand [rad/s²]."""
    return ref[REF.YAW_ACC] + fade * (c[C.YAW_KP] * (ref[REF.YAW] - psi) + c[C.YAW_KD] * (
        ref[REF.YAW_RATE] - yaw_rate))


@inline_kernel
def pi_rejection(
    cs: FloatArray, cs_new: FloatArray, y_meas: FloatArray, c: FloatArray, speed: float,
    ax_dem: float, ay_dem: float, yaw_dem: float, classical_step: bool,
) -> tuple[float, float, float]:
    """PI disturbance rejection on the measured accelerations (paper §3.4.3, Fig. 8).

    The integrators (``cs`` -> ``cs_new``) are clamped to ``pi.integrator_limit_*``; below
    ``mc.low_speed_m_s`` the base has no lateral authority (no slip without motion), so they
    leak toward zero (time constant :data:`STANDSTILL_LEAK_S` at standstill) instead of
    winding up; with washout on, the ax, ay integral gains also scale with speed below
    ``pi.ki_full_speed_m_s`` (issue #11: the crawl limit cycle; ``pi.ki_full_speed_mpc_m_s``
    when not ``classical_step``, a step of a model-predictive plan), and on the classical
    MCA's steps all three stop and leak while the wheels re-align (:func:`realign_gate`).
    Returns the commands (ax, ay [m/s²], yaw
    acceleration [rad/s²]) to MC.
    """
    dt = c[C.DT]
    ex = cs[CS.AX_DEM_PREV] - y_meas[Y.IMU_AX]
    ey = cs[CS.AY_DEM_PREV] - y_meas[Y.IMU_AY]
    ez = cs[CS.YAW_DEM_PREV] - y_meas[Y.IMU_YAW_ACC]
    lim_a = c[C.ILIM_A]
    lim_z = c[C.ILIM_YAW]
    leak = 1.0
    if speed < c[C.V_LOW]:
        leak = 1.0 - dt / STANDSTILL_LEAK_S * (1.0 - speed / c[C.V_LOW])
    # the tire forces follow the demand with the relaxation lag sigma / v: below
    # pi.ki_full_speed_m_s the ax, ay integral gains scale with speed (a constant phase
    # margin). With washout only: there the base crawls under the vehicle's full demand;
    # full-scale runs (paper §4) keep the paper's constant gains.
    ks = 1.0
    v_full = c[C.KI_V_FULL] if classical_step else c[C.KI_V_FULL_MPC]
    if c[C.WO_ON] != 0.0 and speed < v_full:
        ks = speed / v_full
    kz = 1.0
    leak_g = leak
    # not under a model-predictive plan, which is jerk-bounded (the crawl bound) and keeps the
    # heading on the vehicle's at every speed (closed_loop.py): with the gate there a 0.4 rad
    # turn at 0.2 m/s ends 0.05 rad off instead of 0.01
    if classical_step and c[C.WO_ON] != 0.0 and c[C.REALIGN_RAD] > 0.0:
        gate = realign_gate(cs[CS.STEER_MIS], c[C.REALIGN_RAD])
        ks *= gate
        kz = gate
        if c[C.REALIGN_LEAK_S] > 0.0:
            leak_g = leak - (1.0 - gate) * dt / c[C.REALIGN_LEAK_S]
    ix = min(max(leak_g * cs[CS.I_AX] + ks * c[C.KI_AX] * ex * dt, -lim_a), lim_a)
    iy = min(max(leak_g * cs[CS.I_AY] + ks * c[C.KI_AY] * ey * dt, -lim_a), lim_a)
    iz = min(max(leak_g * cs[CS.I_YAW] + kz * c[C.KI_YAW] * ez * dt, -lim_z), lim_z)
    cs_new[CS.I_AX] = ix
    cs_new[CS.I_AY] = iy
    cs_new[CS.I_YAW] = iz
    return (ax_dem + (c[C.KP_AX] * ex + ix), ay_dem + (c[C.KP_AY] * ey + iy),
            yaw_dem + (c[C.KP_YAW] * ez + iz))


@inline_kernel
def realign_gate(mis: float, angle: float) -> float:
    """The PI integrators' gain factor while the wheels re-align (issue #11, washout on):
    1 - smoothstep(``mis`` / ``angle``), ``mis`` [rad] the largest angle between a wheel's
    steer target and its measured steer angle (the previous step's, ``D.STEER_MIS``),
    ``angle`` = ``pi.realign_angle_rad``.

    While a wheel turns toward a new target its force points elsewhere than the allocation
    asked: the acceleration error is the re-alignment's, not a disturbance, and what the
    integrators gathered from it they would release as a jolt once the wheels arrive.
    Measured (sumo-u-turn, gains unscheduled): re-aligning wheels at the drive-offs
    0.3-1.2 rad, wheels following their velocity or holding at a crawl 0.001-0.04 rad."""
    t = mis / angle
    if t >= 1.0:
        return 0.0
    return 1.0 - t * t * (3.0 - 2.0 * t)


@inline_kernel
def full_scale_guard(ref: FloatArray, c: FloatArray, vxb: float, vyb: float, ax_cmd: float,
                     ay_cmd: float) -> tuple[float, float]:
    """When the WMDS drives the maneuver at full scale (washout off): braking to a stop ends
    at standstill instead of reversing the base, and while the vehicle stands the base is
    held (velocity feedback fading in below ``mc.stop_speed_m_s``). ``vxb, vyb`` the
    platform-frame CG velocity [m/s]. Returns the guarded (ax, ay) commands [m/s²]."""
    vstop = c[C.V_STOP]
    if ref[REF.SPEED] >= 0.0 and ax_cmd < 0.0 and vxb < vstop:
        ax_cmd *= max(0.0, vxb) / vstop
    elif ref[REF.SPEED] < 0.0 and ax_cmd > 0.0 and vxb > -vstop:
        ax_cmd *= max(0.0, -vxb) / vstop
    hold = 1.0 - abs(ref[REF.SPEED]) / vstop
    if hold > 0.0:
        ax_cmd -= STOP_HOLD_GAIN_1_S * hold * vxb
        ay_cmd -= STOP_HOLD_GAIN_1_S * hold * vyb
    return ax_cmd, ay_cmd
