"""Wheel unit i (SPEC §2, paper Table 3): drive motor and wheel spin, steer motor and steer
unit under its position servo.

Motors: the electrical circuit L di/dt = v - R i - k_e w (k_e = k_t in SI) discretised
exactly over the step, with a pole-cancelling PI current loop and voltage/current limits.
Hub torque = gear * k_t * i, limited to 1.125 kN m by the current limit (Table 3). No friction
brake. The steer unit turns about the vertical axis (steer-motor torque, tire aligning torque,
bore torque at standstill, bearing friction) under a PID position servo; the steer angle is a
continuous real number (no wrap).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import P, U, X
from plant.smooth import smooth_sign
from plant.tire_transient import clip

FloatArray = NDArray[np.float64]

BEARING_RATE_SCALE_RAD_S = 0.01  # tanh width of the steer bearing Coulomb friction


@inline_kernel
def current_loop(
    i_ref: float, i: float, v_int: float, emf: float, r: float, decay: float,
    kp: float, ki: float, vbus: float, dt: float,
) -> tuple[float, float, float]:
    """PI current loop with back-EMF feed-forward, voltage limit and conditional integration,
    then the exact solution of L di/dt = v - R i - emf over one step (``decay`` =
    exp(-R dt / L)). Returns (new current [A], new integrator [V], applied voltage [V])."""
    err = i_ref - i
    v_unsat = kp * err + v_int + emf
    v = clip(v_unsat, -vbus, vbus)
    if v == v_unsat or (err * (v_unsat - v)) < 0.0:
        v_int = v_int + ki * err * dt
    a = decay
    i_new = a * i + (1.0 - a) * (v - emf) / r
    return i_new, v_int, v


@inline_kernel
def drive_unit(
    x: FloatArray, u: FloatArray, p: FloatArray, i: int, fx: float, my: float,
    r_loaded: float, x_new: FloatArray,
) -> tuple[float, float, float]:
    """Drive motor and wheel spin of wheel ``i``: the current loop on the hub-torque demand
    (its next current and integrator go to ``x_new``), and the spin acceleration from the
    hub torque, the rolling resistance ``my`` and the tire force ``fx`` at the loaded radius.
    Returns (hub torque [N m], spin acceleration [rad/s²], electrical power [W])."""
    dt = p[P.DT]
    omega = x[X.OMEGA + i]
    gear_d = p[P.D_GEAR]
    kt_d = p[P.D_KT]
    i_ref = clip(u[U.HUB_TORQUE + i] / (gear_d * kt_d), -p[P.D_IMAX], p[P.D_IMAX])
    i_d = x[X.I_DRIVE + i]
    hub_torque = gear_d * kt_d * i_d
    emf_d = kt_d * gear_d * omega
    i_d_new, vi_d, v_d = current_loop(
        i_ref, i_d, x[X.VI_DRIVE + i], emf_d, p[P.D_R], p[P.D_DECAY],
        p[P.D_KP], p[P.D_KI], p[P.D_VBUS], dt)
    x_new[X.I_DRIVE + i] = i_d_new
    x_new[X.VI_DRIVE + i] = vi_d
    omega_dot = (hub_torque + my - fx * r_loaded) / p[P.J_WHEEL]
    return hub_torque, omega_dot, v_d * i_d


@inline_kernel
def steer_unit(
    x: FloatArray, u: FloatArray, p: FloatArray, i: int, mz: float, fz: float, fade: float,
    x_new: FloatArray,
) -> tuple[float, float, float, float]:
    """Steer servo (PID, derivative on the measured rate), steer motor and steer unit of
    wheel ``i``: the servo integrator and the motor's current loop advance into ``x_new``.
    ``mz`` the tire's aligning torque [N m]; at (near) standstill (``fade`` > 0) the patch
    turning on the ground adds a bore torque. Returns (steer-motor torque [N m], the torque
    the unit puts back on the platform [N m], the unit's absolute yaw acceleration
    J_s (psi_dd + delta_dd) / J_s [rad/s²], electrical power [W])."""
    dt = p[P.DT]
    delta = x[X.DELTA + i]
    ddot = x[X.DELTA_RATE + i]
    err = u[U.STEER_ANGLE + i] - delta
    gear_s = p[P.S_GEAR]
    kt_s = p[P.S_KT]
    tau_max = gear_s * kt_s * p[P.S_IMAX]
    integ = x[X.SERVO_INT + i] + err * dt
    if p[P.SERVO_KI] * abs(integ) > tau_max:
        integ = math.copysign(tau_max / p[P.SERVO_KI], integ)
    x_new[X.SERVO_INT + i] = integ
    tau_dem = p[P.SERVO_KP] * err + p[P.SERVO_KI] * integ - p[P.SERVO_KD] * ddot
    is_ref = clip(tau_dem / (gear_s * kt_s), -p[P.S_IMAX], p[P.S_IMAX])
    i_s = x[X.I_STEER + i]
    steer_torque = gear_s * kt_s * i_s
    emf_s = kt_s * gear_s * ddot
    i_s_new, vi_s, v_s = current_loop(
        is_ref, i_s, x[X.VI_STEER + i], emf_s, p[P.S_R], p[P.S_DECAY],
        p[P.S_KP], p[P.S_KI], p[P.S_VBUS], dt)
    x_new[X.I_STEER + i] = i_s_new
    x_new[X.VI_STEER + i] = vi_s
    tau_bearing = p[P.BEAR_COULOMB] * smooth_sign(ddot / BEARING_RATE_SCALE_RAD_S) + (
        p[P.BEAR_VISCOUS] * ddot)
    m_bore = 0.0
    if fade > 0.0:
        m_bore = -p[P.BORE_RADIUS] * fz * smooth_sign((x[X.YAW_RATE] + ddot) / p[P.BORE_RATE]
                                                       ) * fade
    steer_acc_abs = (steer_torque - tau_bearing + mz + m_bore) / p[P.J_STEER]
    return steer_torque, -(steer_torque - tau_bearing), steer_acc_abs, v_s * i_s
