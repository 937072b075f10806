"""The virtual WMDS prototype: one fixed step of the plant as a pure kernel.

Replaces the paper's CarMaker multibody model (§3.3). Model content (SPEC §2):

* Planar rigid platform (x, y, psi) carrying the total mass (1200 kg) and the yaw inertia of
  the wheel point masses (945 kg m², Table 2); each steer unit adds its own 1.09 kg m².
* Vertical: a sprung body (heave, roll, pitch) on three body springs/dampers (25 kN/m,
  2.5 kN s/m, §3.3.3) over three unsprung wheels on the tire's vertical spring/damper (Table 1).
  The horizontal tire forces act at ground level; the roll/pitch moment they put on the body
  is the whole-system CG height times their sum (exact for this rigid-planar model, see
  ``docs`` in the README), plus the sprung body's gravity moment when it rolls/pitches. The
  three-point support is statically determinate, so steady loads follow Newton's law.
* Wheel unit i: spin (drive torque vs tire Fx, rolling resistance), steer about the vertical
  axis (steer-motor torque, tire aligning torque, bore torque at standstill, bearing
  friction) under a PID position servo. The steer angle is a continuous real number: no wrap.
* Motors: electrical circuit L di/dt = v - R i - k_e w (k_e = k_t in SI), discretised exactly
  over the step, with a pole-cancelling PI current loop and voltage/current limits. Hub torque
  = gear * k_t * i, limited to 1.125 kN m by the current limit (Table 3). No friction brake.
* Tires: Magic Formula 5.2 (``plant.tire``) evaluated on transient slips kappa', alpha' from
  first-order relaxation (sigma d/dt + |Vx|) updated implicitly, which keeps slip finite at
  standstill (the tread then acts as a spring); below ``low_speed_fade_m_s`` an extra damping
  force proportional to the slip velocity fades in (raised cosine) to damp the tread mode.
* Sensors: IMU at the CG (ax, ay in the platform frame, yaw rate, yaw acceleration), wheel
  speed and steer encoders; noise samples are inputs so the kernel stays pure.

Integration: semi-implicit (symplectic) Euler — velocities from forces at the current
configuration, then positions from the new velocities; first-order states (relaxation,
currents) implicitly/exactly. Plain explicit Euler on the tire/suspension springs drifts.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import allocating_kernel, kernel
from plant.layout import N_WHEELS, NOISE, P, U, X, Y
from plant.params import GRAVITY_M_S2, PlantParams
from plant.plant_tire import load_plant_tire
from plant.smooth import smooth_sign
from plant.tire import mf52_forces, relaxation_lengths, rolling_resistance_moment

FloatArray = NDArray[np.float64]

SLIP_STATE_LIMIT = 1.5  # |kappa'|, |alpha'| bound (the .tir KPU/ALP ranges are +-1.5)
MIN_RELAXATION_M = 1e-3  # keeps the implicit relaxation update defined for a lifted wheel
BEARING_RATE_SCALE_RAD_S = 0.01  # tanh width of the steer bearing Coulomb friction


def build_plant_vector(params: PlantParams) -> FloatArray:
    """Flatten ``params`` into the float64 vector the kernels read (indices :class:`P`)."""
    tire = load_plant_tire(params)
    p = np.zeros(P.N)
    dt = params.solver.dt_s
    p[P.DT] = dt
    p[P.MASS] = params.mass.total_mass_kg
    p[P.IZZ_PLATFORM] = params.mass.total_yaw_inertia_kg_m2
    p[P.J_STEER] = params.mass.steer_unit_yaw_inertia_kg_m2
    p[P.M_SPRUNG] = params.sprung_mass_kg
    p[P.I_ROLL] = params.sprung_roll_inertia_kg_m2
    r0 = tire.unloaded_radius_m
    p[P.H_SPRUNG] = params.sprung_cg_height_m(r0)
    p[P.H_CG] = params.geometry.cg_height_m
    p[P.M_UNSPRUNG] = params.mass.unsprung_mass_kg
    p[P.K_BODY] = params.chassis.body_spring_n_m
    p[P.C_BODY] = params.chassis.body_damper_n_s_m
    p[P.K_TIRE] = tire.vertical_stiffness_n_m
    p[P.C_TIRE] = tire.vertical_damping_n_s_m
    p[P.R0] = r0
    p[P.J_WHEEL] = params.tire.wheel_spin_inertia_kg_m2
    for i, (wx, wy) in enumerate(params.geometry.wheel_positions_m):
        p[P.WHEEL_X + i] = wx
        p[P.WHEEL_Y + i] = wy
    p[P.FZ_STATIC] = params.static_wheel_load_n
    # motors: R, L, k_t, gear, current limit, bus voltage, then the pole-cancelling PI gains
    # (Kp = L wc, Ki = R wc) of the current loop; P.S_* follow P.D_* in the same order
    for base, m in ((P.D_R, params.drive_motor), (P.S_R, params.steer_motor)):
        wc = 2.0 * math.pi * m.current_loop_bandwidth_hz
        p[base:base + 8] = (m.resistance_ohm, m.inductance_h, m.torque_constant_nm_a,
                            m.gear_ratio, m.max_current_a, m.bus_voltage_v,
                            m.inductance_h * wc, m.resistance_ohm * wc)
    p[P.D_DECAY] = math.exp(-params.drive_motor.resistance_ohm * dt
                            / params.drive_motor.inductance_h)
    p[P.S_DECAY] = math.exp(-params.steer_motor.resistance_ohm * dt
                            / params.steer_motor.inductance_h)
    sv = params.steer_servo
    wn = 2.0 * math.pi * sv.natural_frequency_hz
    j = params.mass.steer_unit_yaw_inertia_kg_m2
    p[P.SERVO_KP] = j * wn * wn
    p[P.SERVO_KD] = 2.0 * sv.damping_ratio * j * wn
    p[P.SERVO_KI] = p[P.SERVO_KP] / sv.integral_time_s
    p[P.BEAR_COULOMB] = sv.bearing_coulomb_nm
    p[P.BEAR_VISCOUS] = sv.bearing_viscous_nm_s_rad
    t = params.tire
    p[P.V_FADE] = t.low_speed_fade_m_s
    p[P.C_LOW_X] = t.low_speed_damping_long_n_s_m
    p[P.C_LOW_Y] = t.low_speed_damping_lat_n_s_m
    # bore torque of a circular patch sliding in rotation: (2/3) mu Fz a
    p[P.BORE_RADIUS] = 2.0 / 3.0 * t.friction_scale * t.bore_contact_radius_m
    p[P.BORE_RATE] = t.bore_rate_scale_rad_s
    se = params.sensors
    p[P.ACC_STD] = se.imu_accel_noise_std_m_s2
    p[P.ACC_BIAS_X] = se.imu_accel_bias_x_m_s2
    p[P.ACC_BIAS_Y] = se.imu_accel_bias_y_m_s2
    p[P.GYRO_STD] = se.imu_gyro_noise_std_rad_s
    p[P.GYRO_BIAS] = se.imu_gyro_bias_rad_s
    p[P.YAWACC_STD] = se.imu_yaw_acc_noise_std_rad_s2
    p[P.ENC_STD] = se.encoder_noise_std_rad_s
    p[P.GRAVITY] = GRAVITY_M_S2
    return p


def initial_state(
    params: PlantParams,
    *,
    speed_m_s: float = 0.0,
    heading_rad: float = 0.0,
    yaw_rate_rad_s: float = 0.0,
    steer_rad: tuple[float, float, float] | None = None,
) -> FloatArray:
    """Static equilibrium at the origin, optionally moving at ``speed_m_s`` along ``heading``
    (platform frame) with wheels rolling freely and steered along their velocity."""
    x = np.zeros(X.N)
    tire = load_plant_tire(params)
    kappa0, alpha0 = free_rolling_slips(tire.as_array(), params.static_wheel_load_n,
                                        speed_m_s)
    vx_b = speed_m_s * math.cos(heading_rad)
    vy_b = speed_m_s * math.sin(heading_rad)
    x[X.VEL_X], x[X.VEL_Y], x[X.YAW_RATE] = vx_b, vy_b, yaw_rate_rad_s
    r_loaded = tire.unloaded_radius_m - params.static_wheel_load_n / tire.vertical_stiffness_n_m
    for i, (wx, wy) in enumerate(params.geometry.wheel_positions_m):
        ui = vx_b - yaw_rate_rad_s * wy
        vi = vy_b + yaw_rate_rad_s * wx
        moving = math.hypot(ui, vi) > 1e-9
        if steer_rad is not None:
            delta = steer_rad[i]
        elif moving:
            # steered so that the slip angle is the free-rolling one (no lateral force)
            delta = math.atan2(vi, ui) - alpha0
        else:
            delta = 0.0
        x[X.DELTA + i] = delta
        vcx = math.cos(delta) * ui + math.sin(delta) * vi
        x[X.OMEGA + i] = vcx * (1.0 + kappa0) / r_loaded
        # tread deflections of the equilibrium: at rest the transient slips are free, so they
        # start where the tire's ply steer / conicity and Fx offsets are balanced
        x[X.KAPPA_T + i] = kappa0
        x[X.ALPHA_T + i] = alpha0
    return x


def free_rolling_slips(tp: FloatArray, fz: float, vx: float) -> tuple[float, float]:
    """(kappa, alpha) at which the tire gives Fx = Fy = 0 at load ``fz`` (Newton on the MF):
    the residual shifts (ply steer, conicity, SVx) otherwise push a base that stands still."""
    kappa = 0.0
    alpha = 0.0
    h = 1e-7
    for _ in range(30):
        fx, fy, _ = mf52_forces(tp, fz, kappa, alpha, 0.0, vx)
        fxk, _, _ = mf52_forces(tp, fz, kappa + h, alpha, 0.0, vx)
        _, fya, _ = mf52_forces(tp, fz, kappa, alpha + h, 0.0, vx)
        dk = fx / ((fxk - fx) / h) if fxk != fx else 0.0
        da = fy / ((fya - fy) / h) if fya != fy else 0.0
        kappa -= dk
        alpha -= da
        if abs(dk) < 1e-15 and abs(da) < 1e-15:
            break
    return kappa, alpha


@kernel
def _smooth_fade(speed: float, v_fade: float) -> float:
    """1 at standstill, 0 from ``v_fade`` on, raised cosine in between (C1-smooth)."""
    if speed >= v_fade:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * speed / v_fade))


@kernel
def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


@kernel
def _current_loop(
    i_ref: float, i: float, v_int: float, emf: float, r: float, decay: float,
    kp: float, ki: float, vbus: float, dt: float,
) -> tuple[float, float, float]:
    """PI current loop with back-EMF feed-forward, voltage limit and conditional integration,
    then the exact solution of L di/dt = v - R i - emf over one step (``decay`` =
    exp(-R dt / L)). Returns (new current, new integrator, applied voltage)."""
    err = i_ref - i
    v_unsat = kp * err + v_int + emf
    v = _clip(v_unsat, -vbus, vbus)
    if v == v_unsat or (err * (v_unsat - v)) < 0.0:
        v_int = v_int + ki * err * dt
    a = decay
    i_new = a * i + (1.0 - a) * (v - emf) / r
    return i_new, v_int, v


@kernel
def plant_step(
    x: FloatArray, u: FloatArray, noise: FloatArray, p: FloatArray, tp: FloatArray,
    x_new: FloatArray, y: FloatArray,
) -> None:
    """Advance the plant by one step ``p[P.DT]``.

    Parameters
    ----------
    x : (X.N,) float64
        State at the start of the step (:class:`plant.layout.X`).
    u : (U.N,) float64
        Hub torque demands [N m] and steer angle demands [rad] (:class:`plant.layout.U`).
    noise : (NOISE.N,) float64
        Standard-normal samples for the sensors (zeros for exact sensors).
    p : (P.N,) float64
        Plant parameter vector from :func:`build_plant_vector`.
    tp : float64 array
        Tire coefficient vector (``TireParameters.as_array()``).
    x_new : (X.N,) float64
        Receives the state at the end of the step (may not alias ``x``).
    y : (Y.N,) float64
        Receives the outputs of this step (:class:`plant.layout.Y`).
    """
    dt = p[P.DT]
    g = p[P.GRAVITY]
    psi = x[X.PSI]
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    # CG velocity in the platform frame
    vxb = cpsi * x[X.VEL_X] + spsi * x[X.VEL_Y]
    vyb = -spsi * x[X.VEL_X] + cpsi * x[X.VEL_Y]
    r = x[X.YAW_RATE]

    fbx_sum = 0.0
    fby_sum = 0.0
    mz_platform = 0.0
    m_s = p[P.M_SPRUNG]
    m_u = p[P.M_UNSPRUNG]
    fs0 = m_s * g / 3.0  # static body-spring force per corner
    ft0 = p[P.FZ_STATIC]  # static tire load per wheel
    heave_force = 0.0
    roll_moment = 0.0
    pitch_moment = 0.0

    for i in range(N_WHEELS):
        wx = p[P.WHEEL_X + i]
        wy = p[P.WHEEL_Y + i]
        # ---- vertical: body spring between body corner and unsprung mass, tire below
        zb = x[X.HEAVE] + wy * x[X.ROLL] - wx * x[X.PITCH]
        zbd = x[X.HEAVE_RATE] + wy * x[X.ROLL_RATE] - wx * x[X.PITCH_RATE]
        zu = x[X.ZU + i]
        zud = x[X.ZU_RATE + i]
        f_spring = fs0 + p[P.K_BODY] * (zu - zb) + p[P.C_BODY] * (zud - zbd)
        fz = ft0 - p[P.K_TIRE] * zu - p[P.C_TIRE] * zud
        if fz < 0.0:
            fz = 0.0
        heave_force += f_spring
        roll_moment += f_spring * wy
        pitch_moment -= f_spring * wx
        zu_acc = (fz - f_spring - m_u * g) / m_u

        # ---- wheel kinematics: contact-point velocity in the wheel frame
        delta = x[X.DELTA + i]
        cd = math.cos(delta)
        sd = math.sin(delta)
        ui = vxb - r * wy
        vi = vyb + r * wx
        vcx = cd * ui + sd * vi
        vcy = -sd * ui + cd * vi
        r_loaded = p[P.R0] - fz / p[P.K_TIRE]
        if r_loaded < 0.5 * p[P.R0]:
            r_loaded = 0.5 * p[P.R0]
        omega = x[X.OMEGA + i]
        vsx = vcx - omega * r_loaded

        # ---- transient slip: sigma d(s)/dt + |Vx| s = slip velocity, implicit update
        sig_k, sig_a = relaxation_lengths(tp, fz)
        if sig_k < MIN_RELAXATION_M:
            sig_k = MIN_RELAXATION_M
        if sig_a < MIN_RELAXATION_M:
            sig_a = MIN_RELAXATION_M
        avx = abs(vcx)
        kappa_t = (sig_k * x[X.KAPPA_T + i] / dt - vsx) / (sig_k / dt + avx)
        alpha_t = (sig_a * x[X.ALPHA_T + i] / dt + vcy) / (sig_a / dt + avx)
        kappa_t = _clip(kappa_t, -SLIP_STATE_LIMIT, SLIP_STATE_LIMIT)
        alpha_t = _clip(alpha_t, -SLIP_STATE_LIMIT, SLIP_STATE_LIMIT)
        x_new[X.KAPPA_T + i] = kappa_t
        x_new[X.ALPHA_T + i] = alpha_t

        # ---- tire forces (wheel frame, ISO-W)
        fade = _smooth_fade(avx, p[P.V_FADE])  # low-speed treatment weight
        if fz > 0.0:
            fx, fy, mz = mf52_forces(tp, fz, kappa_t, alpha_t, 0.0, vcx)
            my = rolling_resistance_moment(tp, fz, fx, vcx)
            load = fz / ft0 if fz < ft0 else 1.0
            w = fade * load
            fx -= p[P.C_LOW_X] * w * vsx
            fy -= p[P.C_LOW_Y] * w * vcy
        else:
            fx = 0.0
            fy = 0.0
            mz = 0.0
            my = 0.0
            w = 0.0

        # ---- drive motor (current loop) and wheel spin
        gear_d = p[P.D_GEAR]
        kt_d = p[P.D_KT]
        i_ref = _clip(u[U.HUB_TORQUE + i] / (gear_d * kt_d), -p[P.D_IMAX], p[P.D_IMAX])
        i_d = x[X.I_DRIVE + i]
        hub_torque = gear_d * kt_d * i_d
        emf_d = kt_d * gear_d * omega
        i_d_new, vi_d, v_d = _current_loop(
            i_ref, i_d, x[X.VI_DRIVE + i], emf_d, p[P.D_R], p[P.D_DECAY],
            p[P.D_KP], p[P.D_KI], p[P.D_VBUS], dt)
        x_new[X.I_DRIVE + i] = i_d_new
        x_new[X.VI_DRIVE + i] = vi_d
        omega_dot = (hub_torque + my - fx * r_loaded) / p[P.J_WHEEL]
        x_new[X.OMEGA + i] = omega + omega_dot * dt

        # ---- steer servo (PID, derivative on measured rate), steer motor, steer unit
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
        is_ref = _clip(tau_dem / (gear_s * kt_s), -p[P.S_IMAX], p[P.S_IMAX])
        i_s = x[X.I_STEER + i]
        steer_torque = gear_s * kt_s * i_s
        emf_s = kt_s * gear_s * ddot
        i_s_new, vi_s, v_s = _current_loop(
            is_ref, i_s, x[X.VI_STEER + i], emf_s, p[P.S_R], p[P.S_DECAY],
            p[P.S_KP], p[P.S_KI], p[P.S_VBUS], dt)
        x_new[X.I_STEER + i] = i_s_new
        x_new[X.VI_STEER + i] = vi_s
        tau_bearing = p[P.BEAR_COULOMB] * smooth_sign(ddot / BEARING_RATE_SCALE_RAD_S) + (
            p[P.BEAR_VISCOUS] * ddot)
        # bore torque: the patch turning on the ground at (near) standstill
        m_bore = 0.0
        if fade > 0.0:
            m_bore = -p[P.BORE_RADIUS] * fz * smooth_sign((r + ddot) / p[P.BORE_RATE]) * fade
        # J_s (psi_dd + delta_dd) = tau_m - tau_bearing + Mz + M_bore; psi_dd added below
        # absolute steer-unit acceleration, parked in x_new until psi_dd is known
        x_new[X.DELTA_RATE + i] = (steer_torque - tau_bearing + mz + m_bore) / p[P.J_STEER]
        mz_platform -= steer_torque - tau_bearing

        # ---- forces into the platform frame
        fbx = cd * fx - sd * fy
        fby = sd * fx + cd * fy
        fbx_sum += fbx
        fby_sum += fby
        mz_platform += wx * fby - wy * fbx

        # outputs per wheel
        y[Y.FZ + i] = fz
        y[Y.FX + i] = fx
        y[Y.FY + i] = fy
        y[Y.MZ + i] = mz
        y[Y.KAPPA + i] = kappa_t
        y[Y.ALPHA + i] = alpha_t
        y[Y.HUB_TORQUE + i] = hub_torque
        y[Y.STEER_TORQUE + i] = steer_torque
        y[Y.DRIVE_POWER + i] = v_d * i_d
        y[Y.STEER_POWER + i] = v_s * i_s
        y[Y.WHEEL_SPEED + i] = omega + p[P.ENC_STD] * noise[NOISE.ENCODER + i]
        y[Y.STEER_ANGLE + i] = delta

        # unsprung vertical (semi-implicit)
        zud_new = zud + zu_acc * dt
        x_new[X.ZU_RATE + i] = zud_new
        x_new[X.ZU + i] = zu + zud_new * dt

    # ---- planar platform
    m = p[P.MASS]
    axb = fbx_sum / m
    ayb = fby_sum / m
    psi_dd = mz_platform / p[P.IZZ_PLATFORM]
    ax_e = cpsi * axb - spsi * ayb
    ay_e = spsi * axb + cpsi * ayb
    vx_new = x[X.VEL_X] + ax_e * dt
    vy_new = x[X.VEL_Y] + ay_e * dt
    r_new = r + psi_dd * dt
    x_new[X.VEL_X] = vx_new
    x_new[X.VEL_Y] = vy_new
    x_new[X.YAW_RATE] = r_new
    x_new[X.POS_X] = x[X.POS_X] + vx_new * dt
    x_new[X.POS_Y] = x[X.POS_Y] + vy_new * dt
    x_new[X.PSI] = psi + r_new * dt
    for i in range(N_WHEELS):
        dd_new = x[X.DELTA_RATE + i] + (x_new[X.DELTA_RATE + i] - psi_dd) * dt
        x_new[X.DELTA_RATE + i] = dd_new
        x_new[X.DELTA + i] = x[X.DELTA + i] + dd_new * dt

    # ---- sprung body: heave, roll, pitch (horizontal forces act at ground level)
    h_cg = p[P.H_CG]
    gm = m_s * g * p[P.H_SPRUNG]
    heave_acc = (heave_force - m_s * g) / m_s
    roll_acc = (roll_moment + h_cg * fby_sum + gm * x[X.ROLL]) / p[P.I_ROLL]
    pitch_acc = (pitch_moment - h_cg * fbx_sum + gm * x[X.PITCH]) / p[P.I_ROLL]
    hr = x[X.HEAVE_RATE] + heave_acc * dt
    rr = x[X.ROLL_RATE] + roll_acc * dt
    pr = x[X.PITCH_RATE] + pitch_acc * dt
    x_new[X.HEAVE_RATE] = hr
    x_new[X.ROLL_RATE] = rr
    x_new[X.PITCH_RATE] = pr
    x_new[X.HEAVE] = x[X.HEAVE] + hr * dt
    x_new[X.ROLL] = x[X.ROLL] + rr * dt
    x_new[X.PITCH] = x[X.PITCH] + pr * dt

    # ---- sensors and true accelerations
    y[Y.AX_TRUE] = axb
    y[Y.AY_TRUE] = ayb
    y[Y.YAW_ACC_TRUE] = psi_dd
    y[Y.IMU_AX] = axb + p[P.ACC_BIAS_X] + p[P.ACC_STD] * noise[NOISE.IMU_AX]
    y[Y.IMU_AY] = ayb + p[P.ACC_BIAS_Y] + p[P.ACC_STD] * noise[NOISE.IMU_AY]
    y[Y.IMU_YAW_RATE] = r + p[P.GYRO_BIAS] + p[P.GYRO_STD] * noise[NOISE.IMU_YAW_RATE]
    y[Y.IMU_YAW_ACC] = psi_dd + p[P.YAWACC_STD] * noise[NOISE.IMU_YAW_ACC]


@allocating_kernel
def run_plant(
    x0: FloatArray, u_seq: FloatArray, noise_seq: FloatArray, p: FloatArray, tp: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Run the plant open loop over ``u_seq`` (n, U.N); returns states (n+1, X.N), outputs
    (n, Y.N). ``noise_seq`` is (n, NOISE.N) standard-normal samples (zeros: exact sensors)."""
    n = u_seq.shape[0]
    xs = np.empty((n + 1, x0.shape[0]))
    ys = np.empty((n, Y.N))
    xs[0] = x0
    for k in range(n):
        plant_step(xs[k], u_seq[k], noise_seq[k], p, tp, xs[k + 1], ys[k])
    return xs, ys
