"""The virtual WMDS prototype: one fixed step of the plant as a pure kernel.

Replaces the paper's CarMaker multibody model (§3.3). ``plant_step`` chains one kernel per
block: vertical/suspension (:mod:`plant.suspension`), tire transients and contact forces
(:mod:`plant.tire_transient`), drive and steer units (:mod:`plant.wheel_unit`), platform body
(:mod:`plant.body`), sensors (:mod:`plant.sensors`); the integrator
(:mod:`plant.integrator`) is kept apart. Model content (SPEC §2):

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
from plant.body import platform_acc
from plant.integrator import semi_implicit_euler
from plant.layout import N_WHEELS, A, P, X, Y
from plant.params import GRAVITY_M_S2, PlantParams
from plant.plant_tire import load_plant_tire
from plant.sensors import encoder_output, imu_outputs
from plant.suspension import corner_vertical, sprung_body_acc
from plant.tire import tire_forces
from plant.tire_transient import contact_forces, low_speed_fade, transient_slips
from plant.wheel_unit import drive_unit, steer_unit

FloatArray = NDArray[np.float64]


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
        fx, fy, _ = tire_forces(tp, fz, kappa, alpha, 0.0, vx)
        fxk, _, _ = tire_forces(tp, fz, kappa + h, alpha, 0.0, vx)
        _, fya, _ = tire_forces(tp, fz, kappa, alpha + h, 0.0, vx)
        dk = fx / ((fxk - fx) / h) if fxk != fx else 0.0
        da = fy / ((fya - fy) / h) if fya != fy else 0.0
        kappa -= dk
        alpha -= da
        if abs(dk) < 1e-15 and abs(da) < 1e-15:
            break
    return kappa, alpha


PLANT_WORK = A.N + N_WHEELS  # scratch floats of plant_step: accelerations, steer-unit ones


@kernel
def plant_step(
    x: FloatArray, u: FloatArray, noise: FloatArray, p: FloatArray, tp: FloatArray,
    x_new: FloatArray, y: FloatArray, work: FloatArray,
) -> None:
    """Advance the plant by one step ``p[P.DT]``: the model's blocks give the accelerations
    of the mechanical degrees of freedom (and discretise their own first-order states), then
    :func:`plant.integrator.semi_implicit_euler` advances the mechanics.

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
    work : (PLANT_WORK,) float64
        Scratch.
    """
    dt = p[P.DT]
    g = p[P.GRAVITY]
    acc = work[0:A.N]
    steer_acc_abs = work[A.N:A.N + N_WHEELS]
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
    heave_force = 0.0
    roll_moment = 0.0
    pitch_moment = 0.0
    for i in range(N_WHEELS):
        wx = p[P.WHEEL_X + i]
        wy = p[P.WHEEL_Y + i]
        f_spring, fz, zu_acc = corner_vertical(x, p, i, g)
        acc[A.ZU + i] = zu_acc
        heave_force += f_spring
        roll_moment += f_spring * wy
        pitch_moment -= f_spring * wx

        # contact-point velocity in the wheel frame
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
        vsx = vcx - x[X.OMEGA + i] * r_loaded

        kappa_t, alpha_t = transient_slips(tp, fz, x[X.KAPPA_T + i], x[X.ALPHA_T + i], vcx,
                                           vsx, vcy, dt)
        x_new[X.KAPPA_T + i] = kappa_t
        x_new[X.ALPHA_T + i] = alpha_t
        fade = low_speed_fade(abs(vcx), p[P.V_FADE])  # low-speed treatment weight
        fx, fy, mz, my = contact_forces(p, tp, fz, kappa_t, alpha_t, vcx, vsx, vcy, fade)
        hub_torque, omega_dot, drive_power = drive_unit(x, u, p, i, fx, my, r_loaded, x_new)
        acc[A.OMEGA + i] = omega_dot
        steer_torque, steer_reaction, steer_acc, steer_power = steer_unit(
            x, u, p, i, mz, fz, fade, x_new)
        steer_acc_abs[i] = steer_acc
        mz_platform += steer_reaction

        # forces into the platform frame
        fbx = cd * fx - sd * fy
        fby = sd * fx + cd * fy
        fbx_sum += fbx
        fby_sum += fby
        mz_platform += wx * fby - wy * fbx

        y[Y.FZ + i] = fz
        y[Y.FX + i] = fx
        y[Y.FY + i] = fy
        y[Y.MZ + i] = mz
        y[Y.KAPPA + i] = kappa_t
        y[Y.ALPHA + i] = alpha_t
        y[Y.HUB_TORQUE + i] = hub_torque
        y[Y.STEER_TORQUE + i] = steer_torque
        y[Y.DRIVE_POWER + i] = drive_power
        y[Y.STEER_POWER + i] = steer_power
        y[Y.WHEEL_SPEED + i] = encoder_output(p, noise, i, x[X.OMEGA + i])
        y[Y.STEER_ANGLE + i] = delta

    axb, ayb, psi_dd, ax_e, ay_e = platform_acc(p, cpsi, spsi, fbx_sum, fby_sum, mz_platform)
    acc[A.VEL_X] = ax_e
    acc[A.VEL_Y] = ay_e
    acc[A.YAW] = psi_dd
    for i in range(N_WHEELS):
        # J_s (psi_dd + delta_dd) = tau_m - tau_bearing + Mz + M_bore
        acc[A.STEER + i] = steer_acc_abs[i] - psi_dd
    heave_acc, roll_acc, pitch_acc = sprung_body_acc(x, p, g, heave_force, roll_moment,
                                                     pitch_moment, fbx_sum, fby_sum)
    acc[A.HEAVE] = heave_acc
    acc[A.ROLL] = roll_acc
    acc[A.PITCH] = pitch_acc
    semi_implicit_euler(x, acc, dt, x_new)
    imu_outputs(p, noise, axb, ayb, r, psi_dd, y)


@allocating_kernel
def run_plant(
    x0: FloatArray, u_seq: FloatArray, noise_seq: FloatArray, p: FloatArray, tp: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Run the plant open loop over ``u_seq`` (n, U.N); returns states (n+1, X.N), outputs
    (n, Y.N). ``noise_seq`` is (n, NOISE.N) standard-normal samples (zeros: exact sensors)."""
    n = u_seq.shape[0]
    xs = np.empty((n + 1, x0.shape[0]))
    ys = np.empty((n, Y.N))
    work = np.empty(PLANT_WORK)
    xs[0] = x0
    for k in range(n):
        plant_step(xs[k], u_seq[k], noise_seq[k], p, tp, xs[k + 1], ys[k], work)
    return xs, ys
