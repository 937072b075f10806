"""Per-wheel motion control (paper §3.2, eq. 1-8): steer angle and drive torque.

The wheel's velocity vector comes from the CG velocity and yaw rate (Fig. 6). The wheel may
roll forward or backward: of the two headings along its velocity the one nearer the current
steer angle is taken, so a reversal of motion never asks for a half turn of the steer unit.

* kinematic MC: steer along the velocity, eq. (7); the lateral force is expected to appear.
* dynamic MC: the slip angle alpha with ``c_alpha * alpha = |F| sin(rho - theta - alpha)``
  (eq. 2-5, theta the velocity heading, rho the force direction), steer ``theta + alpha``
  (eq. 8). The root lies in |alpha| <= |F|/c_alpha; found by safeguarded Newton (default) or
  the paper's discrete search.
* longitudinal force: the demanded force projected on the steer direction, eq. (6); drive
  torque M = F_long * r_wheel, eq. (1).
* MF slip model (``mc.slip_model = 1``, beyond the paper's eq. 4): instead of the linear
  ``c_alpha * alpha``, the slip angle and slip ratio at which the Magic Formula tire itself
  (combined slip, at the estimated wheel load) gives the demanded force: the lateral capacity
  left by the longitudinal force and the tire's saturation are then part of the steer command. Falls
  back to the linear model where the tire cannot give the demand, and when rolling backward.
* near standstill (|v_i| < v_stand) no lateral force is possible: the steer target blends
  (smoothstep in |v_i|) from the velocity heading toward the demanded force direction (the
  wheel then pushes along its own axis) once the wheel's force demand exceeds
  ``hold_force_n`` (fully from twice that); below it the previous demand is held. The
  blend is continuous, so there are no jumps and no chatter, and nothing divides by speed.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel, kernel
from plant.layout import U, Y
from plant.smooth import smooth_sign
from plant.tire import tire_forces
from wmds_service.control.allocation import DISTRIBUTE_WORK, distribute_forces, wheel_loads
from wmds_service.control.layout import CS, WS, C, D, McMode, RootFinder, SlipModel

TWO_PI = 2.0 * math.pi
RR_SPEED_SCALE_M_S = 0.1  # tanh width of the rolling-resistance feed-forward
ALPHA_MAX_RAD = 0.35
# MF slip model (mc.slip_model = 1): 2-D Newton on (kappa, alpha)
MF_KAPPA_MAX = 0.3  # search range of the slip ratio
MF_FORCE_TOL_N = 1e-3  # converged when both force residuals are below this
MF_FD_STEP = 1e-7  # forward-difference step of the Jacobian (slip ratio and rad)
MF_NEWTON_ITERATIONS = 20


class MW(IntEnum):
    """Scratch layout of :func:`motion_control_step` (floats from its ``work``)."""

    ALLOC = 0  # distribute_forces' own scratch
    FZ = DISTRIBUTE_WORK  # Newton wheel-load estimates (3) [N]
    F = FZ + 3  # demanded wheel forces Fx_0, Fy_0, Fx_1, ... (6) [N], platform frame
    WEIGHTS = F + 6  # allocation reweighting state (3), warm start
    NU = WEIGHTS + 3  # equal-utilisation multipliers (3), Newton start
    N = NU + 3


@inline_kernel
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    if -math.pi <= a < math.pi:
        return a  # the common case: no fmod
    return (a + math.pi) % TWO_PI - math.pi


@inline_kernel
def smoothstep(t: float) -> float:
    """3 t^2 - 2 t^3 on [0, 1], clipped outside: a C1 blend from 0 to 1."""
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * (3.0 - 2.0 * t)


@inline_kernel
def slip_residual(alpha: float, c_alpha: float, f_mag: float, phi: float, sgn: float) -> float:
    """eq. (4): lateral tire force c*alpha minus the demanded lateral component (eq. 3)."""
    return c_alpha * alpha - sgn * f_mag * math.sin(phi - alpha)


@kernel
def solve_slip_angle(
    c_alpha: float, f_mag: float, phi: float, sgn: float, tol: float, mode: int, step: float,
    guess: float = 0.0,
) -> float:
    """Slip angle [rad] solving eq. (4)/(5) for a force ``f_mag`` at angle ``phi`` to the
    velocity heading; ``sgn`` = -1 when the wheel rolls backward. ``guess`` starts the
    Newton iteration (the previous step's root: one or two iterations then suffice)."""
    bound = f_mag / c_alpha
    if bound > ALPHA_MAX_RAD:
        bound = ALPHA_MAX_RAD
    if bound <= 0.0:
        return 0.0
    if mode == RootFinder.DISCRETE:
        # paper: discrete steps, no interpolation, the best |residual| wins
        n = int(2.0 * bound / step) + 1
        best = 0.0
        best_r = abs(slip_residual(0.0, c_alpha, f_mag, phi, sgn))
        for k in range(n + 1):
            a = -bound + k * step
            r = abs(slip_residual(a, c_alpha, f_mag, phi, sgn))
            if r < best_r:
                best_r = r
                best = a
        return best
    lo = -bound
    hi = bound
    a = guess if lo < guess < hi else 0.0
    r = slip_residual(a, c_alpha, f_mag, phi, sgn)
    # the demand exceeds the linear range when the residual has one sign on the whole
    # bracket: saturate at the bound. For c_alpha > |F| the residual increases strictly
    # (dr/dalpha >= c_alpha - |F|), so only the bound on the side of the root can be
    # beyond it; otherwise both are checked.
    monotone = c_alpha > f_mag
    if (r > 0.0 or not monotone) and slip_residual(lo, c_alpha, f_mag, phi, sgn) > 0.0:
        return lo
    if (r < 0.0 or not monotone) and slip_residual(hi, c_alpha, f_mag, phi, sgn) < 0.0:
        return hi
    # safeguarded Newton: the bracket [lo, hi] always holds the sign change
    for it in range(100):
        if it > 0:
            r = slip_residual(a, c_alpha, f_mag, phi, sgn)
        if r == 0.0:
            return a
        if r > 0.0:
            hi = a
        else:
            lo = a
        dr = c_alpha + sgn * f_mag * math.cos(phi - a)
        a_new = a - r / dr if dr > 0.0 else 0.5 * (lo + hi)
        if abs(a_new - a) < tol:
            return a_new
        if not (lo < a_new < hi):
            a_new = 0.5 * (lo + hi)
        a = a_new
    return a


@inline_kernel
def tire_offset_slip(tp: NDArray[np.float64], c_alpha: float, fz: float, speed: float,
                     sgn: float) -> float:
    """Slip-angle shift [rad] of the tire-offset feed-forward (``mc.tire_offset_feedforward``,
    beyond the paper's eq. 4): the tire gives a lateral force Fy0 at zero slip (ply steer and
    conicity, the MF's SHy / SVy shifts; +47 N per wheel at the static load on the default
    tire, 0.12 m/s² on the platform), which the linear ``c_alpha * alpha`` leaves out. With the
    wheel turned ``alpha`` counter-clockwise from its velocity the steady tire slip angle is
    -alpha rolling forward (``sgn`` = 1) and +alpha backward (``sgn`` = -1), and
    Fy ~ Fy0 - c_alpha * (tire slip angle), so the demand's lateral force needs the linear
    model's alpha plus -sgn Fy0 / c_alpha. Fy0 from the Magic Formula at the estimated load
    ``fz`` [N] and wheel ``speed`` [m/s] (> 0)."""
    if speed <= 1e-9:
        return 0.0
    _, fy0, _ = tire_forces(tp, fz, 0.0, 0.0, 0.0, speed)
    return -sgn * fy0 / c_alpha


@kernel
def _mf_wheel_forces(tp: NDArray[np.float64], fz: float, kappa: float, alpha: float,
                     vx: float) -> tuple[float, float]:
    """Magic Formula (any version, :func:`plant.tire.tire_forces`) steady-state force along
    (x) and to the left of (y) the wheel heading, for a
    wheel turned ``alpha`` counter-clockwise from its velocity: the tire's slip angle is then
    -alpha (the plant's steady transient slip is vcy/|vcx| = -tan(alpha))."""
    fx, fy, _ = tire_forces(tp, fz, kappa, -math.tan(alpha), 0.0, vx)
    return fx, fy


@kernel
def solve_slips_mf(
    tp: NDArray[np.float64], fz: float, f_mag: float, phi: float, speed: float,
    alpha_guess: float, kappa_guess: float, tire_jac: NDArray[np.float64] | None = None,
) -> tuple[float, float, bool]:
    """Slip angle [rad] and slip ratio at which the Magic Formula tire (combined slip, load ``fz``,
    rolling forward at ``speed``) gives the force ``f_mag`` at angle ``phi`` to the velocity
    heading: with the wheel turned by alpha, Fx = |F| cos(phi - alpha) along it and
    Fy = |F| sin(phi - alpha) across it. Returns (alpha, kappa, converged).

    Newton on both residuals from the previous step's root. The tire's partial derivatives
    (dFx/dkappa, dFx/dalpha, dFy/dkappa, dFy/dalpha) come from forward differences, or, when
    ``tire_jac`` (4,) holds the previous step's (nonzero), from there: they change little
    from one step to the next, and are refreshed by differences only when the iteration
    slows down. ``tire_jac`` receives the partials used last.
    """
    alpha = min(max(alpha_guess, -ALPHA_MAX_RAD), ALPHA_MAX_RAD)
    kappa = min(max(kappa_guess, -MF_KAPPA_MAX), MF_KAPPA_MAX)
    h = MF_FD_STEP
    dxk = dxa = dyk = dya = 0.0
    have = False
    if tire_jac is not None and tire_jac[0] * tire_jac[3] - tire_jac[1] * tire_jac[2] != 0.0:
        dxk, dxa, dyk, dya = tire_jac[0], tire_jac[1], tire_jac[2], tire_jac[3]
        have = True
    r_prev = math.inf
    for _ in range(MF_NEWTON_ITERATIONS):
        vx = speed * math.cos(alpha)
        fx, fy = _mf_wheel_forces(tp, fz, kappa, alpha, vx)
        c = f_mag * math.cos(phi - alpha)
        s = f_mag * math.sin(phi - alpha)
        r1 = fx - c
        r2 = fy - s
        r_norm = max(abs(r1), abs(r2))
        if r_norm < MF_FORCE_TOL_N:
            if tire_jac is not None:
                tire_jac[0], tire_jac[1], tire_jac[2], tire_jac[3] = dxk, dxa, dyk, dya
            return alpha, kappa, True
        if not have or r_norm > 0.1 * r_prev:  # none stored, or slow: fresh differences
            fxk, fyk = _mf_wheel_forces(tp, fz, kappa + h, alpha, vx)
            fxa, fya = _mf_wheel_forces(tp, fz, kappa, alpha + h, vx)
            dxk = (fxk - fx) / h
            dyk = (fyk - fy) / h
            dxa = (fxa - fx) / h
            dya = (fya - fy) / h
            have = True
        r_prev = r_norm
        j11 = dxk
        j21 = dyk
        j12 = dxa - s  # d/dalpha of -|F| cos(phi - alpha) = -|F| sin(phi - alpha)
        j22 = dya + c
        det = j11 * j22 - j12 * j21
        if not (abs(det) > 0.0 and math.isfinite(det)):
            return alpha, kappa, False
        kappa -= (r1 * j22 - r2 * j12) / det
        alpha -= (j11 * r2 - j21 * r1) / det
        if abs(kappa) > MF_KAPPA_MAX or abs(alpha) > ALPHA_MAX_RAD:
            return alpha, kappa, False  # beyond the tire's capacity (or its peak)
    return alpha, kappa, False


@inline_kernel
def bounded_steer_step(step: float, f_rate: float, f_mag: float, speed: float, f_floor: float,
                       c_alpha: float, sigma: float, dt: float) -> float:
    """The steer demand's step [rad] toward the target (``step`` wanted) bounded so that
    neither way of changing a wheel's force outruns ``f_rate`` [N/s] (issue #11):

    * turning the wheel turns its force ``f_mag`` [N] with it: |F| d(delta)/dt, so the
      steer demand moves at most f_rate / max(|F|, ``f_floor``) per second;
    * a wheel left misaligned by Delta while rolling at ``speed`` [m/s] builds lateral force
      at c_alpha v Delta / sigma (``sigma`` the relaxation length [m]): the lag behind the
      target stays within f_rate sigma / (c_alpha v), so a rolling wheel follows its
      velocity (a wheel passing the instantaneous centre) and only a crawling one is slowed.
    """
    s_rot = f_rate / max(f_mag, f_floor) * dt
    lag = abs(step) - f_rate * sigma / (c_alpha * max(speed, 1e-9))
    s_max = max(s_rot, lag)
    return min(max(step, -s_max), s_max)


@inline_kernel
def wheel_command(
    c: NDArray[np.float64], tp: NDArray[np.float64], vx: float, vy: float, fx: float,
    fy: float, fz: float, ws: NDArray[np.float64], ws_new: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """Steer demand [rad, unwrapped near the previous one], hub torque [N m] (eq. 1), the
    slip angle [rad] of one wheel and its steer target [rad] (eq. 7/8 or the standstill blend,
    before the crawl bound ``mc.steer_jerk_limit_m_s3``).

    Parameters
    ----------
    c : (C.N,) control vector: the MC mode, c_alpha, the standstill blend, the root finder,
        the slip model
    tp : tire coefficient vector (the MF slip model, ``mc.slip_model = 1``, evaluates it)
    vx, vy : wheel velocity [m/s], platform frame
    fx, fy : demanded wheel force [N], platform frame
    fz : estimated wheel load [N] (the MF slip model's load)
    ws : (WS.N,) this wheel's block of the controller state: the previous steer demand (what
        "hold" holds: holding the measured angle would let a turning wheel keep turning under
        the servo's integral action), the previous slip angle and slip ratio (Newton starts)
        and the MF partials (:func:`solve_slips_mf`)
    ws_new : (WS.N,) receives the block for the next step (the MF partials are read from it
        and updated in place: the caller copies ``ws`` into it first)
    """
    delta_now = ws[WS.DELTA_DEM]
    speed = math.hypot(vx, vy)
    f_mag = math.hypot(fx, fy)
    rho = math.atan2(fy, fx)
    # heading along the velocity, forward or backward, nearer the current steer angle
    if speed > 1e-9:
        theta = math.atan2(vy, vx)
    else:
        theta = delta_now
    sgn = 1.0
    if abs(wrap_pi(theta - delta_now)) > 0.5 * math.pi:
        theta = theta + math.pi
        sgn = -1.0
    alpha = 0.0
    kappa = 0.0
    shift = 0.0  # the tire-offset feed-forward's part of alpha (not a Newton start)
    if int(c[C.DYNAMIC]) == McMode.DYNAMIC:
        solved = False
        if f_mag > 0.0:
            phi = wrap_pi(rho - theta)
            if int(c[C.SLIP_MODEL]) == SlipModel.MAGIC_FORMULA and sgn > 0.0 and fz > 0.0:
                alpha, kappa, solved = solve_slips_mf(
                    tp, fz, f_mag, phi, speed, ws[WS.ALPHA_PREV], ws[WS.KAPPA_PREV],
                    ws_new[WS.MF_JAC:WS.MF_JAC + 4])
            if not solved:
                kappa = 0.0
                alpha = solve_slip_angle(c[C.C_ALPHA], f_mag, phi, sgn, c[C.ROOT_TOL],
                                         int(c[C.ROOT_MODE]), c[C.ROOT_STEP],
                                         ws[WS.ALPHA_PREV])
        # (washout on only, like the crawl measures: the full-scale runs of the paper's
        # comparison keep eq. (8) as it stands; `wmds reproduce` unchanged)
        if not solved and c[C.TIRE_OFFSET_FF] != 0.0 and c[C.WO_ON] != 0.0 and fz > 0.0:
            shift = tire_offset_slip(tp, c[C.C_ALPHA], fz, speed, sgn)
    w = smoothstep(speed / c[C.V_STAND])
    # force-direction heading (or its opposite), nearer the current angle
    rho_h = rho
    if abs(wrap_pi(rho_h - delta_now)) > 0.5 * math.pi:
        rho_h = rho_h + math.pi
    # the force direction takes over only for a clear demand (f_hold .. 2 f_hold), so that
    # small residual demands at standstill do not turn the wheels around
    wf = (1.0 - w) * smoothstep(f_mag / c[C.F_HOLD] - 1.0)
    wv = w
    wh = 1.0 - w - wf + 1e-6  # hold the current angle for what is left
    a_tot = alpha + shift
    if w >= 1.0:
        target = theta + a_tot  # moving: eq. (7) / (8) exactly, no blend
    else:
        hx = wv * math.cos(theta + a_tot) + wf * math.cos(rho_h) + wh * math.cos(delta_now)
        hy = wv * math.sin(theta + a_tot) + wf * math.sin(rho_h) + wh * math.sin(delta_now)
        target = math.atan2(hy, hx)
        j_mis = c[C.MISALIGN_JERK]
        if (j_mis > 0.0 and c[C.WO_ON] != 0.0 and speed > 1e-9
                and int(c[C.DYNAMIC]) == McMode.DYNAMIC):
            # a wheel rolling at speed v misaligned by e from its velocity heading (plus the
            # slip asked for) builds lateral force at c_alpha v e / sigma: e bounded so that
            # this stays within m j, the bound faded in (smoothstep) over
            # mc.crawl_misalign_fade_m_s (free at standstill, the target continuous in v).
            # Dynamic MC only (measured there); on the kinematic MC's predicted heading it
            # made the crawl worse (hwenv-roundabout kinOLC: RMS yaw-acceleration error
            # 0.29 -> 1.02 rad/s^2, sumo-right-turn kinOLC jerk p99 7.4 -> 15.0 m/s^3)
            e_max = j_mis * c[C.MASS] * c[C.SIGMA_Y] / (c[C.C_ALPHA] * speed)
            base = theta + a_tot
            dev = wrap_pi(target - base)
            dev_b = min(max(dev, -e_max), e_max)
            target = base + dev + smoothstep(speed / c[C.MISALIGN_FADE]) * (dev_b - dev)
    step = wrap_pi(target - delta_now)
    j_lim = c[C.STEER_JERK]
    wl = smoothstep(speed / c[C.V_LOW])
    if j_lim > 0.0 and c[C.WO_ON] != 0.0 and wl < 1.0:
        # at a crawl only: faded out (smoothstep) up to mc.low_speed_m_s, eq. (7)/(8) above
        step_b = bounded_steer_step(step, j_lim * c[C.MASS], f_mag, speed, c[C.F_HOLD],
                                    c[C.C_ALPHA], c[C.SIGMA_Y], c[C.DT])
        step = wl * step + (1.0 - wl) * step_b
    delta_dem = delta_now + step
    f_long = f_mag * math.cos(rho - delta_dem)  # eq. (6)
    ws_new[WS.DELTA_DEM] = delta_dem
    ws_new[WS.ALPHA_PREV] = alpha * w
    ws_new[WS.KAPPA_PREV] = kappa
    return delta_dem, f_long * c[C.R_WHEEL], a_tot * w, target  # eq. (1)


@inline_kernel
def spin_damping_torque(c: NDArray[np.float64], y_meas: NDArray[np.float64], i: int,
                        vx: float, vy: float, fz: float) -> float:
    """Damping torque [N m] of wheel ``i``'s spin on its tread (beyond the paper, issue #11).

    The wheel's spin inertia on the tire's longitudinal tread spring is a ~25 Hz mode that
    the tire damps only through |v| / sigma_k; allocation changes ring it at a crawl. The
    drive subtracts c r_l (omega r_l - v_roll): ``mc.spin_damping_n_s_m`` times the
    measured slip velocity (encoder x loaded radius R0 - Fz/kz at the estimated load ``fz``
    minus the present rolling speed along the measured steer angle; ``vx, vy`` the wheel
    velocity [m/s], platform frame), faded out (smoothstep) up to
    ``mc.spin_damping_speed_m_s``.
    """
    dm = y_meas[Y.STEER_ANGLE + i]
    v_now = math.cos(dm) * vx + math.sin(dm) * vy
    w_sd = 1.0 - smoothstep(abs(v_now) / c[C.SPIN_DAMP_V])
    r_l = c[C.R0_TIRE] - fz / c[C.K_TIRE]
    return c[C.SPIN_DAMP] * w_sd * r_l * (y_meas[Y.WHEEL_SPEED + i] * r_l - v_now)


@inline_kernel
def motion_control_step(
    cs: NDArray[np.float64], cs_new: NDArray[np.float64], c: NDArray[np.float64],
    tp: NDArray[np.float64], ax_cmd: float, ay_cmd: float, yaw_cmd: float, vxb: float,
    vyb: float, speed: float, yaw_rate: float, fade: float, y_meas: NDArray[np.float64],
    u: NDArray[np.float64], d: NDArray[np.float64], work: NDArray[np.float64],
) -> float:
    """Motion control for one step (paper §3.2): the commanded CG accelerations to hub
    torques and steer angles ``u`` (U.N,).

    Force and moment demand (m a, Izz psi_dd), Newton wheel loads at CG height, the
    equal-utilisation distribution over the three wheels (warm-started from ``cs``), then
    per wheel :func:`wheel_command` at the wheel's velocity from the platform-frame CG
    velocity ``vxb, vyb`` (``speed`` its magnitude) and ``yaw_rate``, plus the
    rolling-resistance feed-forward and, with washout on, the wheel-spin damping on the
    latest encoders ``y_meas`` (:func:`spin_damping_torque`).
    ``fade`` (0 at standstill, 1 above ``mc.low_speed_m_s``) scales the kinematic MC's
    prediction horizon. Writes the per-wheel diagnostics into ``d``; ``work`` (MW.N,)
    scratch. Returns the demanded friction utilisation max_i |F_i|/Fz_i before the cap.
    """
    m = c[C.MASS]
    fz = work[MW.FZ:MW.FZ + 3]
    wheel_loads(ax_cmd, ay_cmd, m, c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], fz)
    f = work[MW.F:MW.F + 6]
    weights = work[MW.WEIGHTS:MW.WEIGHTS + 3]
    nu = work[MW.NU:MW.NU + 3]
    for i in range(3):
        weights[i] = cs[CS.ALLOC_W + i]
        nu[i] = cs[CS.ALLOC_NU + i]
    util = distribute_forces(
        m * ax_cmd, m * ay_cmd, c[C.IZZ] * yaw_cmd, fz, c[C.WHEEL_X:C.WHEEL_X + 3],
        c[C.WHEEL_Y:C.WHEEL_Y + 3], int(c[C.ALLOC_IT]), c[C.MU_LIM], f, weights,
        work[MW.ALLOC:MW.ALLOC + DISTRIBUTE_WORK], nu, int(c[C.ALLOC_WNORM]))
    for i in range(3):
        cs_new[CS.ALLOC_W + i] = weights[i]
        cs_new[CS.ALLOC_NU + i] = nu[i]
    # kinematic MC: the wheels are oriented along their predicted motion (paper §3.2, Fig. 6),
    # the velocity the commanded accelerations give after the horizon tau (platform frame:
    # dv_b/dt = a_b - omega x v_b). The dynamic MC steers from the present velocity and
    # provides the lateral force by its explicit slip angle instead (eq. 8).
    tau = c[C.T_PRED] * fade if int(c[C.DYNAMIC]) == McMode.KINEMATIC else 0.0
    # only the part of the acceleration normal to the path turns the velocity; the tangential
    # part would flip the predicted heading when braking at low speed
    axv = ax_cmd + yaw_rate * vyb
    ayv = ay_cmd - yaw_rate * vxb
    if speed > 1e-9:
        ex_ = vxb / speed
        ey_ = vyb / speed
        at = axv * ex_ + ayv * ey_
        axv -= at * ex_
        ayv -= at * ey_
    vxp = vxb + tau * axv
    vyp = vyb + tau * ayv
    rp = yaw_rate + tau * yaw_cmd
    mis = 0.0  # the re-alignment still to go: the largest |target - measured steer angle|
    for i in range(3):
        wx = c[C.WHEEL_X + i]
        wy = c[C.WHEEL_Y + i]
        vwx = vxp - rp * wy
        vwy = vyp + rp * wx
        b = CS.WHEEL + i * WS.N
        delta_dem, torque, alpha, target = wheel_command(
            c, tp, vwx, vwy, f[2 * i], f[2 * i + 1], fz[i], cs[b:b + WS.N],
            cs_new[b:b + WS.N])
        mis = max(mis, abs(wrap_pi(target - y_meas[Y.STEER_ANGLE + i])))
        # rolling-resistance feed-forward on eq. (1): My = R0 Fz QSY1 against the rolling
        # direction of the wheel along its steer direction (smooth through standstill)
        v_roll = math.cos(delta_dem) * vwx + math.sin(delta_dem) * vwy
        torque += c[C.RR_COEF] * fz[i] * smooth_sign(v_roll / RR_SPEED_SCALE_M_S)
        if c[C.SPIN_DAMP] > 0.0 and c[C.WO_ON] != 0.0:
            torque -= spin_damping_torque(c, y_meas, i, vxb - yaw_rate * wy,
                                          vyb + yaw_rate * wx, fz[i])
        u[U.HUB_TORQUE + i] = torque
        if (c[C.STEER_LAG_K] > 0.0 and c[C.WO_ON] != 0.0
                and int(c[C.DYNAMIC]) == McMode.DYNAMIC):
            # steer-lag correction (dynamic MC, washout on only): the servo lags its demand
            # at a crawl (the bore torque against the turning patch), which leaves slip the
            # demand did not ask for; the demand plus K times the measured lag, clipped,
            # faded in with the wheel speed over mc.standstill_speed_m_s. Not for the
            # kinematic MC: its demand is the predicted motion's heading, ahead of the wheel
            # by design, and the gain on that lead made its steering ring (sumo-reverse-park
            # kinOLC: steer rate peak 0.41 -> 4.36 rad/s, RMS ax error 0.095 -> 0.173 m/s^2)
            lim = c[C.STEER_LAG_LIM]
            lag = min(max(delta_dem - y_meas[Y.STEER_ANGLE + i], -lim), lim)
            w_roll = smoothstep(math.hypot(vwx, vwy) / c[C.V_STAND])
            u[U.STEER_ANGLE + i] = delta_dem + c[C.STEER_LAG_K] * w_roll * lag
        else:
            u[U.STEER_ANGLE + i] = delta_dem
        d[D.SLIP_DEM + i] = alpha
        d[D.FZ_EST + i] = fz[i]
        d[D.F_DEM + i] = math.hypot(f[2 * i], f[2 * i + 1])
    d[D.STEER_MIS] = mis
    cs_new[CS.STEER_MIS] = mis
    return util
