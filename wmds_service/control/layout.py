"""Named indices of the control chain's float64 arrays, and its modes as integer constants.

Modes travel in the float control vector (``C.STATE_SRC`` ...) and are read back with
``int(c[...])`` and compared with these constants; on/off switches are 0.0 or 1.0.
"""

from __future__ import annotations

from enum import IntEnum


class StateSource(IntEnum):
    """Where motion control and washout get the platform's motion from (``mc.state_source``)."""

    CALCULATED = 0  # the IMU integrated from the known initial state (paper §4.2)
    IDEAL = 1  # the plant's true state
    OBSERVER = 2  # the Kalman filter on the IMU and the wheel encoders


class McMode(IntEnum):
    """Per-wheel motion control (paper §3.2)."""

    KINEMATIC = 0  # steer along the wheel velocity, eq. (7)
    DYNAMIC = 1  # plus the slip angle of the demanded lateral force, eq. (8)


class RootFinder(IntEnum):
    """How the dynamic MC solves eq. (4) for the slip angle (``mc.root_finder``)."""

    NEWTON = 0  # safeguarded Newton on the bracket |alpha| <= |F| / c_alpha
    DISCRETE = 1  # the paper's discrete search over steps of ``mc.discrete_step_rad``


class SlipModel(IntEnum):
    """Tire model of the dynamic MC (``mc.slip_model``)."""

    LINEAR = 0  # F_y = c_alpha alpha, eq. (4)
    MAGIC_FORMULA = 1  # the MF 5.2 tire itself, combined slip


class McaMode(IntEnum):
    """Motion cueing algorithm (``mca.mode``)."""

    CLASSICAL = 0  # tilt coordination + washout (paper §3.1, Fig. 3)
    MPC = 1  # model-predictive cueing in the hall (wmds_service.control.mpc)


class REF(IntEnum):
    """Reference (simulated vehicle) sample per step, vehicle frame."""

    AX = 0  # m/s^2
    AY = 1  # m/s^2
    YAW_RATE = 2  # rad/s
    YAW_ACC = 3  # rad/s^2
    YAW = 4  # rad, vehicle heading relative to its start
    SPEED = 5  # m/s, vehicle speed (negative when reversing)
    # the model-predictive MCA's per-step demand (``mca.mode = mpc``), filled between chunks by
    # :mod:`wmds_service.control.mpc` (zeros otherwise)
    MPC_ON = 6  # 1: this step takes the MPC demand; 0: the classical MCA (fallback)
    MPC_AX_E = 7  # m/s^2, CG acceleration demand, earth frame
    MPC_AY_E = 8
    MPC_TILT_X = 9  # rad, tilt angle rendering ax (nose up +)
    MPC_TILT_X_RATE = 10  # rad/s
    MPC_TILT_Y = 11  # rad, tilt angle rendering ay (left side up +)
    MPC_TILT_Y_RATE = 12
    N = 13


class WS(IntEnum):
    """Per-wheel block of the controller state (the per-wheel command reads and writes one)."""

    DELTA_DEM = 0  # rad, previous steer demand: held at standstill
    ALPHA_PREV = 1  # rad, previous slip-angle demand, Newton start
    KAPPA_PREV = 2  # previous slip ratio of the MF slip model, Newton start
    MF_JAC = 3  # the MF slip model's tire partials (3..6): dFx/dk, dFx/da, dFy/dk, dFy/da
    N = 7


class CS(IntEnum):
    """Controller state."""

    PSI_EST = 0  # rad, platform yaw (calculated: integrated gyro)
    VX_EST = 1  # m/s, CG velocity, earth frame
    VY_EST = 2
    PX_EST = 3  # m, CG displacement from the origin, earth frame
    PY_EST = 4
    I_AX = 5  # m/s^2, PI integrators
    I_AY = 6
    I_YAW = 7  # rad/s^2
    TILT_X = 8  # rad, tilt rendering ax (nose up +)
    TILT_X_RATE = 9
    TILT_Y = 10  # rad, tilt rendering ay (left side up +)
    TILT_Y_RATE = 11
    AX_DEM_PREV = 12  # previous MCA demand, for the PI error against the latest IMU sample
    AY_DEM_PREV = 13
    YAW_DEM_PREV = 14
    WHEEL = 15  # per-wheel blocks (15..35): wheel i at WHEEL + i * WS.N, fields in WS
    ALLOC_W = 36  # allocation reweighting state (36..38), warm start
    ALLOC_NU = 39  # previous equal-utilisation multipliers (39..41), allocation Newton start
    OBS_Z = 42  # observer estimate (42..49): px, py, vx, vy, psi, b_ax, b_ay, b_r
    OBS_P = 50  # observer covariance, 8x8 row-major (50..113)
    STEER_MIS = 114  # rad, the previous step's D.STEER_MIS (the PI's re-alignment gate)
    N = 115


class D(IntEnum):
    """Controller diagnostics per step."""

    AX_DEM = 0  # MCA output: translational demand at the CG, platform frame
    AY_DEM = 1
    YAW_ACC_DEM = 2
    AX_CMD = 3  # after the PI (what MC allocates)
    AY_CMD = 4
    YAW_ACC_CMD = 5
    TILT_X = 6  # rad
    TILT_Y = 7
    UTIL_MAX = 8  # demanded friction utilisation max_i |F_i|/Fz_i (before the cap)
    SLIP_DEM = 9  # rad, demanded slip angle per wheel (9..11)
    FZ_EST = 12  # N, Newton wheel-load estimate per wheel (12..14)
    F_DEM = 15  # N, |F_i| demanded per wheel after the cap (15..17)
    VX_EST = 18  # m/s, CG velocity the controller used (its state source), earth frame
    VY_EST = 19
    PSI_EST = 20  # rad, heading the controller used
    STEER_MIS = 21  # rad, the wheels' re-alignment still to go: max_i |steer target - measured|
    N = 22


class C(IntEnum):
    """Flat control-parameter vector."""

    DT = 0
    G = 1
    MASS = 2
    IZZ = 3
    H_CG = 4
    WHEEL_X = 5  # 5..7
    WHEEL_Y = 8  # 8..10
    R_WHEEL = 11
    LOAD_INV = 12  # 12..20, 3x3 row-major inverse of the wheel-load equations
    TC_ON = 21
    TC_RATE = 22
    TC_ACC = 23
    TC_MAX = 24
    WO_ON = 25
    WO_KV = 26
    WO_KD = 27
    DYNAMIC = 28  # 1: dynamic MC (eq. 8), 0: kinematic MC (eq. 7)
    C_ALPHA = 29
    MU_LIM = 30
    V_STAND = 31
    F_HOLD = 32
    ALLOC_IT = 33
    ROOT_TOL = 34
    ROOT_MODE = 35
    ROOT_STEP = 36
    STATE_SRC = 37  # 0 calculated, 1 ideal, 2 observer
    CLOSED = 38  # 1: PI feedback on (CLC)
    KP_AX = 39
    KP_AY = 40
    KP_YAW = 41
    KI_AX = 42
    KI_AY = 43
    KI_YAW = 44
    ILIM_A = 45
    ILIM_YAW = 46
    T_PRED = 47  # s, prediction horizon of the wheel velocity
    YAW_KP = 48  # 1/s^2, yaw-orientation feedback (all setups, paper §3.4.1)
    YAW_KD = 49  # 1/s
    RR_COEF = 50  # m, rolling-resistance lever R0 * QSY1 (feed-forward M = c * Fz)
    FULL_SCALE = 51  # 1: the WMDS drives the maneuver at full scale (washout off)
    V_STOP = 52  # m/s, full scale: braking fades out below this forward speed
    V_LOW = 53  # m/s, below: yaw-orientation feedback and prediction fade, PI leaks
    SLIP_MODEL = 54  # dynamic MC: 0 linear c_alpha (eq. 4), 1 MF 5.2 combined slip
    OBS_ACC_STD = 55  # m/s^2, observer: IMU accelerometer noise per sample
    OBS_GYRO_STD = 56  # rad/s, gyro noise per sample
    OBS_ACC_WALK = 57  # m/s^2/sqrt(s), accelerometer bias random walk
    OBS_GYRO_WALK = 58  # rad/s/sqrt(s), gyro bias random walk
    OBS_ODO_STD = 59  # m/s, rolling-speed measurement noise
    OBS_ODO_SLIP = 60  # -, plus this fraction of the wheel speed
    OBS_LAT_STD = 61  # m/s, no-side-slip pseudo-measurement noise
    OBS_LAT_SLIP = 62  # -, plus this fraction of the wheel speed
    OBS_ACC_BIAS0 = 63  # m/s^2, initial accelerometer bias uncertainty (std)
    OBS_GYRO_BIAS0 = 64  # rad/s, initial gyro bias uncertainty (std)
    R0_TIRE = 65  # m, unloaded tire radius (observer: loaded rolling radius R0 - Fz / kz)
    K_TIRE = 66  # N/m, tire vertical stiffness
    OBS_SIDE_SLIP = 67  # 1: the observer uses the no-side-slip pseudo-measurement
    KI_V_FULL = 68  # m/s, the ax, ay integral gains scale with speed below this (0: off)
    SPIN_DAMP = 69  # N s/m, wheel-spin damping on the measured longitudinal slip velocity
    SPIN_DAMP_V = 70  # m/s, wheel speed from which the spin damping is faded out
    STEER_JERK = 71  # m/s^3, washout on: steer demand force-rate bound m j per wheel (0: off)
    SIGMA_Y = 72  # m, lateral relaxation length of the tire (the steer bound's slip lag)
    MCA_MODE = 73  # 0 classical (tilt coordination + washout), 1 model-predictive (McaMode)
    REALIGN_RAD = 74  # rad, washout on: the PI integrators stop while the wheels re-align (0: off)
    REALIGN_LEAK_S = 75  # s, ... and leak with this time constant meanwhile (0: they hold)
    KI_V_FULL_MPC = 76  # m/s, KI_V_FULL on the steps of a model-predictive plan (0: off)
    ALLOC_WNORM = 77  # allocation weight normalisation: 0 by the largest, 1 by the middle
    TIRE_OFFSET_FF = 78  # 1: the linear dynamic MC adds the tire's zero-slip lateral force
    STEER_LAG_K = 79  # -, washout on: steer demand plus this times the measured lag (0: off)
    STEER_LAG_LIM = 80  # rad, ... the lag clipped to this
    MISALIGN_JERK = 81  # m/s^3, washout on: the blended steer target's departure from the
    #                     velocity heading bounded by m j sigma / (c_alpha v) (0: off)
    MISALIGN_FADE = 82  # m/s, ... the bound faded in (smoothstep) up to this wheel speed
    N = 83
