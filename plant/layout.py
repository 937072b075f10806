"""Named indices of the plant's explicit float64 arrays: state, inputs, outputs, parameters.

Three wheel units, index ``i`` in 0..2; per-wheel quantities are stored as ``BASE + i``.
"""

from __future__ import annotations

from enum import IntEnum

N_WHEELS = 3


class X(IntEnum):
    """Plant state. Planar pose/velocity in the earth frame, vertical motion as deviations
    from static equilibrium, per-wheel blocks of three."""

    POS_X = 0  # m, CG position, earth frame
    POS_Y = 1  # m
    PSI = 2  # rad, yaw angle (unwrapped)
    VEL_X = 3  # m/s, CG velocity, earth frame
    VEL_Y = 4  # m/s
    YAW_RATE = 5  # rad/s
    HEAVE = 6  # m, sprung CG vertical deviation (up +)
    HEAVE_RATE = 7  # m/s
    ROLL = 8  # rad, about platform x (left side up +)
    ROLL_RATE = 9
    PITCH = 10  # rad, about platform y (nose down +)
    PITCH_RATE = 11
    ZU = 12  # m, unsprung vertical deviation, wheels 0..2 (12..14)
    ZU_RATE = 15  # m/s (15..17)
    OMEGA = 18  # rad/s, wheel spin (18..20)
    DELTA = 21  # rad, steer angle relative to the platform, unwrapped (21..23)
    DELTA_RATE = 24  # rad/s (24..26)
    I_DRIVE = 27  # A, drive motor current (27..29)
    I_STEER = 30  # A, steer motor current (30..32)
    VI_DRIVE = 33  # V, drive current-loop integrator (33..35)
    VI_STEER = 36  # V, steer current-loop integrator (36..38)
    SERVO_INT = 39  # rad s, steer servo integral of angle error (39..41)
    KAPPA_T = 42  # -, transient longitudinal slip (42..44)
    ALPHA_T = 45  # rad, transient slip angle (45..47)
    N = 48


class A(IntEnum):
    """Accelerations of the plant's mechanical degrees of freedom, what the model gives the
    integrator (:mod:`plant.integrator`) for one step."""

    VEL_X = 0  # m/s^2, CG acceleration, earth frame
    VEL_Y = 1
    YAW = 2  # rad/s^2, platform yaw acceleration
    OMEGA = 3  # rad/s^2, wheel spin (3..5)
    STEER = 6  # rad/s^2, steer acceleration relative to the platform (6..8)
    ZU = 9  # m/s^2, unsprung vertical (9..11)
    HEAVE = 12  # m/s^2, sprung body
    ROLL = 13  # rad/s^2
    PITCH = 14  # rad/s^2
    N = 15


class U(IntEnum):
    """Plant inputs per step (the paper's CarMaker interface, §3.3.5)."""

    HUB_TORQUE = 0  # N m, hub torque demand, wheels 0..2 (0..2)
    STEER_ANGLE = 3  # rad, steer angle demand relative to the platform (3..5)
    N = 6


class NOISE(IntEnum):
    """Standard-normal samples per step, drawn outside the kernel (seeded)."""

    IMU_AX = 0
    IMU_AY = 1
    IMU_YAW_RATE = 2
    IMU_YAW_ACC = 3
    ENCODER = 4  # 4..6
    N = 7


class Y(IntEnum):
    """Plant outputs per step: sensor measurements, then true-state diagnostics."""

    IMU_AX = 0  # m/s^2, CG acceleration in the platform frame (measured)
    IMU_AY = 1
    IMU_YAW_RATE = 2  # rad/s
    IMU_YAW_ACC = 3  # rad/s^2
    WHEEL_SPEED = 4  # rad/s, encoders (4..6)
    STEER_ANGLE = 7  # rad, steer encoders (7..9)
    AX_TRUE = 10  # m/s^2, true CG acceleration, platform frame
    AY_TRUE = 11
    YAW_ACC_TRUE = 12  # rad/s^2
    FZ = 13  # N, wheel loads (13..15)
    FX = 16  # N, tire longitudinal force, wheel frame (16..18)
    FY = 19  # N, tire lateral force, wheel frame (19..21)
    MZ = 22  # N m, aligning torque (22..24)
    KAPPA = 25  # -, transient longitudinal slip (25..27)
    ALPHA = 28  # rad, transient slip angle (28..30)
    HUB_TORQUE = 31  # N m, actual hub torque (31..33)
    STEER_TORQUE = 34  # N m, actual steer motor torque at the steer axis (34..36)
    DRIVE_POWER = 37  # W, electrical power of the drive motors (37..39)
    STEER_POWER = 40  # W, electrical power of the steer motors (40..42)
    N = 43


class P(IntEnum):
    """Flat plant-parameter vector passed to the compiled kernels (built by plant.model)."""

    DT = 0
    MASS = 1
    IZZ_PLATFORM = 2
    J_STEER = 3
    M_SPRUNG = 4
    I_ROLL = 5
    H_SPRUNG = 6  # m, sprung CG height
    H_CG = 7  # m, whole-system CG height (lever of the horizontal tire forces)
    M_UNSPRUNG = 8
    K_BODY = 9
    C_BODY = 10
    K_TIRE = 11
    C_TIRE = 12
    R0 = 13
    J_WHEEL = 14
    WHEEL_X = 15  # 15..17
    WHEEL_Y = 18  # 18..20
    FZ_STATIC = 21
    # drive motor
    D_R = 22
    D_L = 23
    D_KT = 24
    D_GEAR = 25
    D_IMAX = 26
    D_VBUS = 27
    D_KP = 28
    D_KI = 29
    # steer motor
    S_R = 30
    S_L = 31
    S_KT = 32
    S_GEAR = 33
    S_IMAX = 34
    S_VBUS = 35
    S_KP = 36
    S_KI = 37
    # steer servo
    SERVO_KP = 38
    SERVO_KD = 39
    SERVO_KI = 40
    BEAR_COULOMB = 41
    BEAR_VISCOUS = 42
    # tire treatment
    V_FADE = 43
    C_LOW_X = 44
    C_LOW_Y = 45
    BORE_RADIUS = 46
    BORE_RATE = 47
    # sensors
    ACC_STD = 48
    ACC_BIAS_X = 49
    ACC_BIAS_Y = 50
    GYRO_STD = 51
    GYRO_BIAS = 52
    YAWACC_STD = 53
    ENC_STD = 54
    GRAVITY = 55
    D_DECAY = 56  # exp(-R dt / L) of the drive motor circuit over one step
    S_DECAY = 57  # the same for the steer motor
    N = 58
