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
  ``c_alpha * alpha``, the slip angle and slip ratio at which the MF 5.2 tire itself (combined
  slip, at the estimated wheel load) gives the demanded force: the lateral capacity left by
  the longitudinal force and the tire's saturation are then part of the steer command. Falls
  back to the linear model where the tire cannot give the demand, and when rolling backward.
* near standstill (|v_i| < v_stand) no lateral force is possible: the steer target blends
  (smoothstep in |v_i|) from the velocity heading toward the demanded force direction (the
  wheel then pushes along its own axis) once the wheel's force demand exceeds
  ``hold_force_n`` (fully from twice that); below it the previous demand is held. The
  blend is continuous, so there are no jumps and no chatter, and nothing divides by speed.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.tire import mf52_forces

TWO_PI = 2.0 * math.pi
ALPHA_MAX_RAD = 0.35
# MF slip model (mc.slip_model = 1): 2-D Newton on (kappa, alpha)
MF_KAPPA_MAX = 0.3  # search range of the slip ratio
MF_FORCE_TOL_N = 1e-3  # converged when both force residuals are below this
MF_FD_STEP = 1e-7  # forward-difference step of the Jacobian (slip ratio and rad)
MF_NEWTON_ITERATIONS = 20


@kernel
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    if -math.pi <= a < math.pi:
        return a  # the common case: no fmod
    return (a + math.pi) % TWO_PI - math.pi


@kernel
def smoothstep(t: float) -> float:
    """3 t^2 - 2 t^3 on [0, 1], clipped outside: a C1 blend from 0 to 1."""
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * (3.0 - 2.0 * t)


@kernel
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
    if mode == 1:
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


@kernel
def _mf_wheel_forces(tp: NDArray[np.float64], fz: float, kappa: float, alpha: float,
                     vx: float) -> tuple[float, float]:
    """MF 5.2 steady-state force along (x) and to the left of (y) the wheel heading, for a
    wheel turned ``alpha`` counter-clockwise from its velocity: the tire's slip angle is then
    -alpha (the plant's steady transient slip is vcy/|vcx| = -tan(alpha))."""
    fx, fy, _ = mf52_forces(tp, fz, kappa, -math.tan(alpha), 0.0, vx)
    return fx, fy


@kernel
def solve_slips_mf(
    tp: NDArray[np.float64], fz: float, f_mag: float, phi: float, speed: float,
    alpha_guess: float, kappa_guess: float, tire_jac: NDArray[np.float64] | None = None,
) -> tuple[float, float, bool]:
    """Slip angle [rad] and slip ratio at which the MF 5.2 tire (combined slip, load ``fz``,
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


@kernel
def wheel_command(
    vx: float, vy: float, fx: float, fy: float, delta_now: float, dynamic: float,
    c_alpha: float, v_stand: float, f_hold: float, r_wheel: float, tol: float,
    root_mode: int, root_step: float, alpha_guess: float = 0.0, slip_model: int = 0,
    tp: NDArray[np.float64] | None = None, fz: float = 0.0, kappa_guess: float = 0.0,
    tire_jac: NDArray[np.float64] | None = None,
) -> tuple[float, float, float, float]:
    """Steer demand [rad, unwrapped near ``delta_now``], hub torque [N m], slip angle [rad]
    and the slip ratio of the MF slip model (0 for the linear one).

    ``vx, vy`` wheel velocity and ``fx, fy`` demanded wheel force, platform frame;
    ``delta_now`` the previous steer demand (what "hold" holds: holding the measured angle
    would let a turning wheel keep turning under the servo's integral action).
    ``slip_model`` 1 with the tire vector ``tp`` and the wheel load ``fz`` [N]: the slip
    angle from the MF 5.2 tire (:func:`solve_slips_mf`, ``tire_jac`` its partials, carried
    from step to step) instead of eq. (4).
    """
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
    if dynamic > 0.5 and f_mag > 0.0:
        phi = wrap_pi(rho - theta)
        solved = False
        if slip_model == 1 and tp is not None and sgn > 0.0 and fz > 0.0:
            alpha, kappa, solved = solve_slips_mf(tp, fz, f_mag, phi, speed, alpha_guess,
                                                  kappa_guess, tire_jac)
        if not solved:
            kappa = 0.0
            alpha = solve_slip_angle(c_alpha, f_mag, phi, sgn, tol, root_mode, root_step,
                                     alpha_guess)
    w = smoothstep(speed / v_stand)
    # force-direction heading (or its opposite), nearer the current angle
    rho_h = rho
    if abs(wrap_pi(rho_h - delta_now)) > 0.5 * math.pi:
        rho_h = rho_h + math.pi
    # the force direction takes over only for a clear demand (f_hold .. 2 f_hold), so that
    # small residual demands at standstill do not turn the wheels around
    wf = (1.0 - w) * smoothstep(f_mag / f_hold - 1.0)
    wv = w
    wh = 1.0 - w - wf + 1e-6  # hold the current angle for what is left
    if w >= 1.0:
        target = theta + alpha  # moving: eq. (7) / (8) exactly, no blend
    else:
        hx = wv * math.cos(theta + alpha) + wf * math.cos(rho_h) + wh * math.cos(delta_now)
        hy = wv * math.sin(theta + alpha) + wf * math.sin(rho_h) + wh * math.sin(delta_now)
        target = math.atan2(hy, hx)
    delta_dem = delta_now + wrap_pi(target - delta_now)
    f_long = f_mag * math.cos(rho - delta_dem)  # eq. (6)
    return delta_dem, f_long * r_wheel, alpha * w, kappa  # eq. (1)
