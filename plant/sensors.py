"""Sensors (SPEC §2): an IMU at the CG (ax, ay in the platform frame, yaw rate, yaw
acceleration) with bias and noise, and the wheel-speed encoders. Noise samples are inputs
(standard normal, drawn outside the kernel) so the kernel stays pure."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import NOISE, P, Y

FloatArray = NDArray[np.float64]


@inline_kernel
def imu_outputs(
    p: FloatArray, noise: FloatArray, axb: float, ayb: float, yaw_rate: float, psi_dd: float,
    y: FloatArray,
) -> None:
    """The true CG accelerations and the IMU's measurement of them into ``y``: ``axb, ayb``
    [m/s², platform frame], ``yaw_rate`` [rad/s] at the start of the step, ``psi_dd``
    [rad/s²]."""
    y[Y.AX_TRUE] = axb
    y[Y.AY_TRUE] = ayb
    y[Y.YAW_ACC_TRUE] = psi_dd
    y[Y.IMU_AX] = axb + p[P.ACC_BIAS_X] + p[P.ACC_STD] * noise[NOISE.IMU_AX]
    y[Y.IMU_AY] = ayb + p[P.ACC_BIAS_Y] + p[P.ACC_STD] * noise[NOISE.IMU_AY]
    y[Y.IMU_YAW_RATE] = yaw_rate + p[P.GYRO_BIAS] + p[P.GYRO_STD] * noise[NOISE.IMU_YAW_RATE]
    y[Y.IMU_YAW_ACC] = psi_dd + p[P.YAWACC_STD] * noise[NOISE.IMU_YAW_ACC]


@inline_kernel
def encoder_output(p: FloatArray, noise: FloatArray, i: int, omega: float) -> float:
    """Wheel ``i``'s encoder reading of its spin rate ``omega`` [rad/s]."""
    return omega + p[P.ENC_STD] * noise[NOISE.ENCODER + i]
