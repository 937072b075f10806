"""State observer: an extended Kalman filter on the IMU and the wheel encoders.

The paper's toolchain integrates the IMU from the known initial state ("calculated" DS
states) and suspects the drift of that integration for kinOLC's drift (§4.2); it names a
state observer on noisy sensors as future work. This one (``mc.state_source = 2``) estimates

    z = (px, py, vx, vy, psi, b_ax, b_ay, b_r)

(CG position and velocity in the earth frame, heading, and the biases of the IMU's two
accelerometers, platform frame, and of its gyro). The IMU drives the prediction, integrated
like the calculated states (semi-implicit: velocity, then position from the new velocity).
Scalar measurements then correct it, one wheel at a time (sequential updates, each
linearised at the latest estimate):

* rolling: the encoder's wheel speed times the loaded radius R0 - Fz/kz (the wheel load from
  the measured accelerations, Newton's law for the three-point support: load transfer
  changes the radius by up to 8 % here) is the wheel-centre velocity along the wheel (its
  steer encoder angle) plus the longitudinal slip, which enters as noise proportional to the
  speed;
* optional (``observer.side_slip_measurement``), no side slip: the velocity across the wheel
  is that of the slip angle the motion control demanded for it, again with noise
  proportional to the speed.

The bias states are estimated only when given a prior (``observer.initial_*_bias_std``);
by default they stay zero. Both options let the encoders' systematic errors (slip, the load
estimate's radius) into the estimate, which drifted by metres per second on the 12.2 m/s
figure eight. Without a position or heading measurement (no tracking system in the hall)
position and heading are dead-reckoned; the encoders bound the velocity error instead of
letting an accelerometer bias integrate.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.layout import X, Y
from wmds_service.control.allocation import wheel_loads
from wmds_service.control.layout import CS, WS, C

FloatArray = NDArray[np.float64]
N_OBS = 8  # estimated states
PX, PY, VX, VY, PSI, BAX, BAY, BR = range(N_OBS)
OBSERVER_WORK = 2 * N_OBS * N_OBS + 2 * N_OBS + 3  # scratch: F, F P, h, P h, wheel loads


def initial_observer_state(cs: FloatArray, x0: FloatArray, dt: float,
                           acc_bias_std: float, gyro_bias_std: float) -> None:
    """Write the observer's initial estimate and covariance into the controller state
    ``cs``: the known initial state one step back (its first prediction lands on ``x0``,
    as for the calculated states), biases zero with the given standard deviations."""
    z = cs[CS.OBS_Z:CS.OBS_Z + N_OBS]
    z[:] = 0.0
    z[PX] = x0[X.POS_X] - x0[X.VEL_X] * dt
    z[PY] = x0[X.POS_Y] - x0[X.VEL_Y] * dt
    z[VX] = x0[X.VEL_X]
    z[VY] = x0[X.VEL_Y]
    z[PSI] = x0[X.PSI] - x0[X.YAW_RATE] * dt
    p = np.zeros((N_OBS, N_OBS))
    p[PX, PX] = p[PY, PY] = 1e-6  # m^2: the start is known
    p[VX, VX] = p[VY, VY] = 1e-6  # (m/s)^2
    p[PSI, PSI] = 1e-8  # rad^2
    p[BAX, BAX] = p[BAY, BAY] = acc_bias_std**2
    p[BR, BR] = gyro_bias_std**2
    cs[CS.OBS_P:CS.OBS_P + N_OBS * N_OBS] = p.ravel()


@kernel
def _scalar_update(z: FloatArray, p: FloatArray, h: FloatArray, innovation: float,
                   variance: float, ph: FloatArray) -> None:
    """Kalman update of (z, p) with one scalar measurement: row ``h``, innovation and
    measurement variance; ``ph`` is scratch (N_OBS,)."""
    n = N_OBS
    for j in range(n):
        acc = 0.0
        for k in range(n):
            acc += p[j * n + k] * h[k]
        ph[j] = acc
    s = variance
    for k in range(n):
        s += h[k] * ph[k]
    if not (s > 0.0):
        return
    for j in range(n):
        z[j] += ph[j] / s * innovation
    for j in range(n):
        kj = ph[j] / s
        for k in range(n):
            p[j * n + k] -= kj * ph[k]


@kernel
def observer_step(
    cs: FloatArray, cs_new: FloatArray, y_meas: FloatArray, c: FloatArray, work: FloatArray,
) -> tuple[float, float, float, float, float, float]:
    """One predict/correct step from the latest sensor sample ``y_meas``; reads the estimate
    and covariance from ``cs`` and writes them to ``cs_new``. Returns the estimated
    (psi, vx, vy, px, py, yaw rate) for the controller (earth-frame velocity/position)."""
    n = N_OBS
    dt = c[C.DT]
    z = cs_new[CS.OBS_Z:CS.OBS_Z + n]
    p = cs_new[CS.OBS_P:CS.OBS_P + n * n]
    z0 = cs[CS.OBS_Z:CS.OBS_Z + n]
    p0 = cs[CS.OBS_P:CS.OBS_P + n * n]
    f = work[0:n * n]
    fp = work[n * n:2 * n * n]
    h = work[2 * n * n:2 * n * n + n]
    ph = work[2 * n * n + n:2 * n * n + 2 * n]
    fz = work[2 * n * n + 2 * n:2 * n * n + 2 * n + 3]

    # ---- prediction with the IMU sample
    psi = z0[PSI]
    cp = math.cos(psi)
    sp = math.sin(psi)
    abx = y_meas[Y.IMU_AX] - z0[BAX]
    aby = y_meas[Y.IMU_AY] - z0[BAY]
    aex = cp * abx - sp * aby
    aey = sp * abx + cp * aby
    rate = y_meas[Y.IMU_YAW_RATE] + y_meas[Y.IMU_YAW_ACC] * dt - z0[BR]
    for j in range(n):
        z[j] = z0[j]
    z[VX] = z0[VX] + aex * dt
    z[VY] = z0[VY] + aey * dt
    z[PX] = z0[PX] + z[VX] * dt
    z[PY] = z0[PY] + z[VY] * dt
    z[PSI] = psi + rate * dt
    # Jacobian of the prediction
    for j in range(n * n):
        f[j] = 0.0
    for j in range(n):
        f[j * n + j] = 1.0
    # d(vx, vy)/d(psi, b_ax, b_ay)
    dv = ((-aey * dt, -cp * dt, sp * dt), (aex * dt, -sp * dt, -cp * dt))
    for row, prow in ((VX, PX), (VY, PY)):
        d = dv[row - VX]
        f[row * n + PSI] = d[0]
        f[row * n + BAX] = d[1]
        f[row * n + BAY] = d[2]
        f[prow * n + row] = dt
        f[prow * n + PSI] = d[0] * dt
        f[prow * n + BAX] = d[1] * dt
        f[prow * n + BAY] = d[2] * dt
    f[PSI * n + BR] = -dt
    # P = F P0 F^T + Q
    for i in range(n):
        for k in range(n):
            acc = 0.0
            for j in range(n):
                acc += f[i * n + j] * p0[j * n + k]
            fp[i * n + k] = acc
    for i in range(n):
        for k in range(i, n):
            acc = 0.0
            for j in range(n):
                acc += fp[i * n + j] * f[k * n + j]
            p[i * n + k] = acc
            p[k * n + i] = acc
    qv = (c[C.OBS_ACC_STD] * dt) ** 2
    p[VX * n + VX] += qv
    p[VY * n + VY] += qv
    p[PX * n + PX] += qv * dt * dt
    p[PY * n + PY] += qv * dt * dt
    p[PSI * n + PSI] += (c[C.OBS_GYRO_STD] * dt) ** 2
    qb = c[C.OBS_ACC_WALK] ** 2 * dt
    p[BAX * n + BAX] += qb
    p[BAY * n + BAY] += qb
    p[BR * n + BR] += c[C.OBS_GYRO_WALK] ** 2 * dt

    # ---- corrections: rolling speed and no side slip of each wheel
    gyro = y_meas[Y.IMU_YAW_RATE] + y_meas[Y.IMU_YAW_ACC] * dt
    wheel_loads(abx, aby, c[C.MASS], c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], fz)
    for i in range(3):
        wx = c[C.WHEEL_X + i]
        wy = c[C.WHEEL_Y + i]
        delta = y_meas[Y.STEER_ANGLE + i]
        for lateral in range(2 if c[C.OBS_SIDE_SLIP] != 0.0 else 1):
            cps = math.cos(z[PSI])
            sps = math.sin(z[PSI])
            vxb = cps * z[VX] + sps * z[VY]
            vyb = -sps * z[VX] + cps * z[VY]
            r = gyro - z[BR]
            ux = vxb - r * wy
            uy = vyb + r * wx
            cd = math.cos(delta)
            sd = math.sin(delta)
            cds = math.cos(delta + z[PSI])
            sds = math.sin(delta + z[PSI])
            speed = math.hypot(ux, uy)
            for j in range(n):
                h[j] = 0.0
            if lateral == 0:
                predicted = ux * cd + uy * sd
                radius = c[C.R0_TIRE] - max(fz[i], 0.0) / c[C.K_TIRE]
                measured = y_meas[Y.WHEEL_SPEED + i] * radius
                h[VX] = cds
                h[VY] = sds
                h[PSI] = cd * vyb - sd * vxb
                h[BR] = wy * cd - wx * sd
                std = c[C.OBS_ODO_STD] + c[C.OBS_ODO_SLIP] * speed
            else:
                predicted = -ux * sd + uy * cd
                measured = -speed * math.sin(cs[CS.WHEEL + i * WS.N + WS.ALPHA_PREV])
                h[VX] = -sds
                h[VY] = cds
                h[PSI] = -sd * vyb - cd * vxb
                h[BR] = -(sd * wy + cd * wx)
                std = c[C.OBS_LAT_STD] + c[C.OBS_LAT_SLIP] * speed
            _scalar_update(z, p, h, measured - predicted, std * std, ph)
    return z[PSI], z[VX], z[VY], z[PX], z[PY], gyro - z[BR]
