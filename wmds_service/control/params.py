"""Control-chain parameters (``wmds_service/data/control_default.toml``) and the four setups."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant.params import (
    GRAVITY_M_S2,
    ParameterError,
    PlantParams,
    build_sections,
    read_toml,
    replace_dotted,
    section_keys,
)
from plant.plant_tire import is_default_tire, load_file_tire, load_plant_tire
from plant.resources import package_path
from plant.tire import cornering_stiffness, rolling_resistance_lever_m
from wmds_service.control.layout import C, McaMode, RootFinder, SlipModel, StateSource

DEFAULT_CONTROL_FILE = package_path("wmds_service", "data", "control_default.toml")


@dataclass(frozen=True, slots=True, kw_only=True)
class Setup:
    """A control setup of paper §3.4."""

    name: str
    dynamic_mc: bool
    closed_loop: bool
    description: str


SETUPS: dict[str, Setup] = {
    s.name: s
    for s in (
        Setup(name="kinOLC", dynamic_mc=False, closed_loop=False,
              description="kinematic MC (eq. 7), open loop (paper §3.4.1)"),
        Setup(name="dynOLC", dynamic_mc=True, closed_loop=False,
              description="dynamic MC with linear cornering stiffness (eq. 8), open loop"),
        Setup(name="kinCLC", dynamic_mc=False, closed_loop=True,
              description="kinematic MC + PI disturbance rejection on ax, ay, yaw acc"),
        Setup(name="dynCLC", dynamic_mc=True, closed_loop=True,
              description="dynamic MC + PI disturbance rejection (paper's best)"),
    )
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Tilt:
    """Tilt coordination (paper §3.1)."""

    enabled: int = 1
    max_rate_rad_s: float = 0.1
    max_acc_rad_s2: float = 0.1
    max_angle_rad: float = 0.2


@dataclass(frozen=True, slots=True, kw_only=True)
class Washout:
    """Washout: a = -(v / tau_v + d / tau_d^2) (paper Fig. 3)."""

    enabled: int = 1
    tau_v_s: float = 3.0
    tau_d_s: float = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Yaw:
    """Yaw-orientation feedback (paper §3.4.1: the open-loop setups' only feedback)."""

    orientation_kp_1_s2: float = 4.0
    orientation_kd_1_s: float = 2.8


@dataclass(frozen=True, slots=True, kw_only=True)
class MotionControl:
    """Motion control (paper §3.2)."""

    cornering_stiffness_n_rad: float = 67000.0
    cornering_stiffness_scale: float = 1.0
    friction_limit: float = 0.9
    standstill_speed_m_s: float = 0.3
    low_speed_m_s: float = 2.0
    hold_force_n: float = 200.0
    allocation_iterations: int = 3
    allocation_weight_norm: int = 0
    root_tolerance_rad: float = 1e-12
    root_finder: int = 0
    discrete_step_rad: float = 0.0005
    state_source: int = 0
    prediction_horizon_s: float = 0.15
    rolling_resistance_feedforward: int = 1
    tire_offset_feedforward: int = 1
    steer_lag_gain: float = 3.0
    steer_lag_limit_rad: float = 0.02
    crawl_misalign_jerk_m_s3: float = 2.0
    crawl_misalign_fade_m_s: float = 0.08
    stop_speed_m_s: float = 0.3
    slip_model: int = 0
    spin_damping_n_s_m: float = 2500.0
    spin_damping_speed_m_s: float = 5.0
    steer_jerk_limit_m_s3: float = 2.0
    relaxation_length_m: float = 0.33


@dataclass(frozen=True, slots=True, kw_only=True)
class Observer:
    """Extended Kalman filter on the IMU and wheel encoders (``mc.state_source = 2``)."""

    imu_accel_std_m_s2: float = 0.05
    imu_gyro_std_rad_s: float = 0.002
    odometry_std_m_s: float = 0.02
    odometry_slip_ratio: float = 0.02
    side_slip_measurement: int = 0
    lateral_std_m_s: float = 0.05
    lateral_slip_ratio: float = 0.05
    initial_accel_bias_std_m_s2: float = 0.0
    initial_gyro_bias_std_rad_s: float = 0.0
    accel_bias_walk_m_s2_sqrt_s: float = 0.0
    gyro_bias_walk_rad_s_sqrt_s: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PI:
    """PI disturbance rejection (paper §3.4.3, Table 4; Kp = 0)."""

    kp_ax: float = 0.0
    kp_ay: float = 0.0
    kp_yaw: float = 0.0
    ki_ax_1_s: float = 8.0
    ki_ay_1_s: float = 8.0
    ki_yaw_1_s: float = 8.0
    integrator_limit_m_s2: float = 4.0
    integrator_limit_rad_s2: float = 2.0
    ki_full_speed_m_s: float = 3.0
    realign_angle_rad: float = 0.1
    realign_leak_s: float = 0.5
    ki_full_speed_mpc_m_s: float = 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Mca:
    """Motion cueing algorithm choice and the model-predictive MCA's parameters
    (:mod:`wmds_service.control.mpc`; units and sources in control_default.toml)."""

    mode: int = 0  # McaMode: 0 classical, 1 mpc (names accepted on input)
    preview: int = 1
    solver: int = 1  # MPC_SOLVERS: 0 osqp, 1 piqp (names accepted on input)
    solve_period_s: float = 0.1
    step_s: float = 0.1
    stage_growth: float = 1.5
    horizon_s: float = 3.0
    prediction_decay_s: float = 1.5
    prediction_trend_s: float = 0.5
    onset_passthrough: int = 1
    w_classical: float = 1.0
    classical_substep_s: float = 0.02
    jerk_along_force: int = 2
    jerk_along_wheels: int = 2
    jerk_wheels_stages: int = 2
    jerk_wheels_max_speed_m_s: float = 0.3
    tracking_lag: int = 0
    tracking_lag_max_s: float = 0.5
    rest_deadband: int = 2
    w_rest_l1: float = 30.0
    rest_speed_m_s: float = 0.05
    canal_model: int = 2
    w_canal_hinge: float = 15.0
    canal_hinge_fraction: float = 0.85
    w_canal_hinge_roll: float = 0.0
    canal_hinge_speed_m_s: float = 0.0
    canal_quadratic: int = 0
    hall_radius_m: float = 10.0
    hall_x_m: float = 0.0
    hall_y_m: float = 0.0
    hall_margin_m: float = 0.6
    hall_faces: int = 12
    capability_fraction: float = 0.25
    w_perceived: float = 1.0
    w_tilt_rate: float = 1.0
    w_tilt: float = 0.0
    w_position_1_m2: float = 0.01
    w_velocity_s2_m2: float = 0.1
    w_terminal_position_1_m2: float = 10.0
    w_terminal_velocity_s2_m2: float = 10.0
    w_jerk_s6_m2: float = 0.001
    w_tilt_acc_s4: float = 1.0
    w_slack_1_m2: float = 1.0e5
    max_iter: int = 400
    eps: float = 3.0e-3
    fallback_hold_s: float = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlParams:
    mca: Mca = Mca()
    tilt: Tilt = Tilt()
    washout: Washout = Washout()
    yaw: Yaw = Yaw()
    mc: MotionControl = MotionControl()
    pi: PI = PI()
    observer: Observer = Observer()


CONTROL_SECTIONS: dict[str, type] = {
    "mca": Mca, "tilt": Tilt, "washout": Washout, "yaw": Yaw, "mc": MotionControl, "pi": PI,
    "observer": Observer}
STATE_SOURCES = ("calculated", "ideal", "observer")
MCA_MODES = {m.name.lower(): int(m) for m in McaMode}
MPC_SOLVERS = {"osqp": 0, "piqp": 1}  # mca.solver (wmds_service.control.mpc)
_SWITCH_NAMES = {"true": 1, "false": 0, "on": 1, "off": 0}


def _named_values(values: Mapping[str, Any], prefix: str = "mca.") -> dict[str, Any]:
    """``mca.mode`` by name (classical, mpc) and ``mca.preview`` as true/false, turned into
    the integers the parameter set holds; anything else passes unchanged (and is checked by
    the loader). ``values`` maps keys (``prefix`` + name) to values."""
    out = dict(values)
    mode_key, preview_key = prefix + "mode", prefix + "preview"
    mode = out.get(mode_key)
    if isinstance(mode, str):
        if mode.strip().lower() not in MCA_MODES:
            raise ParameterError("mca.mode", f"unknown mode '{mode}'", tuple(MCA_MODES))
        out[mode_key] = MCA_MODES[mode.strip().lower()]
    solver_key = prefix + "solver"
    solver = out.get(solver_key)
    if isinstance(solver, str):
        if solver.strip().lower() not in MPC_SOLVERS:
            raise ParameterError("mca.solver", f"unknown QP solver '{solver}'",
                                 tuple(MPC_SOLVERS))
        out[solver_key] = MPC_SOLVERS[solver.strip().lower()]
    preview = out.get(preview_key)
    if isinstance(preview, bool):
        out[preview_key] = int(preview)
    elif isinstance(preview, str):
        if preview.strip().lower() not in _SWITCH_NAMES:
            raise ParameterError("mca.preview", f"expected true or false, got '{preview}'",
                                 ("true", "false"))
        out[preview_key] = _SWITCH_NAMES[preview.strip().lower()]
    return out


def control_keys() -> tuple[str, ...]:
    return section_keys(CONTROL_SECTIONS)


def _validate(p: ControlParams) -> None:
    for key in control_keys():
        sec, name = key.split(".")
        v = getattr(getattr(p, sec), name)
        if v < 0:
            raise ParameterError(key, f"must be >= 0, got {v}")
    for key in ("tilt.max_rate_rad_s", "tilt.max_acc_rad_s2", "washout.tau_v_s",
                "washout.tau_d_s", "mc.cornering_stiffness_n_rad", "mc.friction_limit",
                "mc.standstill_speed_m_s", "mc.allocation_iterations",
                "mc.root_tolerance_rad", "mc.discrete_step_rad", "mc.cornering_stiffness_scale",
                "mc.stop_speed_m_s", "mc.low_speed_m_s", "mc.spin_damping_speed_m_s",
                "mc.relaxation_length_m"):
        sec, name = key.split(".")
        if getattr(getattr(p, sec), name) <= 0:
            raise ParameterError(key, "must be > 0")
    for key in ("tilt.enabled", "washout.enabled"):
        sec, name = key.split(".")
        if getattr(getattr(p, sec), name) not in (0, 1):
            raise ParameterError(key, "must be 0 (off) or 1 (on)")
    for key, modes in (("mc.root_finder", RootFinder), ("mc.slip_model", SlipModel),
                       ("mc.state_source", StateSource)):
        sec, name = key.split(".")
        if getattr(getattr(p, sec), name) not in tuple(modes):
            raise ParameterError(key, "must be " + " or ".join(
                f"{int(m)} ({m.name.lower().replace('_', ' ')})" for m in modes))
    if p.mc.allocation_weight_norm not in (0, 1):
        raise ParameterError("mc.allocation_weight_norm",
                             "must be 0 (by the largest weight) or 1 (by the middle weight)")
    if p.mc.rolling_resistance_feedforward not in (0, 1):
        raise ParameterError("mc.rolling_resistance_feedforward", "must be 0 (off) or 1 (on)")
    if p.mc.tire_offset_feedforward not in (0, 1):
        raise ParameterError("mc.tire_offset_feedforward", "must be 0 (off) or 1 (on)")
    if p.mc.steer_lag_gain < 0.0:
        raise ParameterError("mc.steer_lag_gain", "must be >= 0 (0: off)")
    if p.mc.steer_lag_limit_rad <= 0.0:
        raise ParameterError("mc.steer_lag_limit_rad", "must be > 0")
    if p.mc.crawl_misalign_jerk_m_s3 < 0.0:
        raise ParameterError("mc.crawl_misalign_jerk_m_s3", "must be >= 0 (0: off)")
    if p.mc.crawl_misalign_fade_m_s <= 0.0:
        raise ParameterError("mc.crawl_misalign_fade_m_s", "must be > 0")
    if p.observer.side_slip_measurement not in (0, 1):
        raise ParameterError("observer.side_slip_measurement", "must be 0 (off) or 1 (on)")
    for key in ("observer.imu_accel_std_m_s2", "observer.imu_gyro_std_rad_s",
                "observer.odometry_std_m_s", "observer.lateral_std_m_s"):
        sec, name = key.split(".")
        if getattr(getattr(p, sec), name) <= 0:
            raise ParameterError(key, "must be > 0")
    _validate_mca(p.mca)
    if p.tilt.max_angle_rad >= 0.6:
        raise ParameterError("tilt.max_angle_rad", "must be < 0.6 rad")


def _validate_mca(m: Mca) -> None:
    if m.mode not in tuple(McaMode):
        raise ParameterError("mca.mode", "must be classical (0) or mpc (1)", tuple(MCA_MODES))
    if m.preview not in (0, 1):
        raise ParameterError("mca.preview", "must be 0/false or 1/true")
    if m.onset_passthrough not in (0, 1):
        raise ParameterError("mca.onset_passthrough", "must be 0 (off) or 1 (on)")
    if not 0 < m.classical_substep_s <= m.step_s:
        raise ParameterError("mca.classical_substep_s",
                             f"must be in (0, mca.step_s], got {m.classical_substep_s}")
    if m.jerk_along_force not in (0, 1, 2):
        raise ParameterError("mca.jerk_along_force",
                             "must be 0 (never), 1 (always) or 2 (only without preview)")
    if m.rest_speed_m_s <= 0:
        raise ParameterError("mca.rest_speed_m_s", f"must be > 0, got {m.rest_speed_m_s}")
    if m.canal_hinge_fraction <= 0:
        raise ParameterError("mca.canal_hinge_fraction",
                             f"must be > 0, got {m.canal_hinge_fraction}")
    if m.canal_quadratic not in (0, 1):
        raise ParameterError("mca.canal_quadratic", "must be 0 or 1")
    # the options of the kind 0 never, 1 always, 2 only with preview (mpc.with_preview_switch)
    for name in ("jerk_along_wheels", "tracking_lag", "rest_deadband", "canal_model"):
        if getattr(m, name) not in (0, 1, 2):
            raise ParameterError(f"mca.{name}",
                                 "must be 0 (never), 1 (always) or 2 (only with preview)")
    for name, zero in (("prediction_trend_s", ""), ("w_classical", ""),
                       ("tracking_lag_max_s", ""), ("w_rest_l1", ""),
                       ("jerk_wheels_stages", " (0: every stage)"),
                       ("jerk_wheels_max_speed_m_s", " (0: any speed)"),
                       ("w_canal_hinge", ""), ("w_canal_hinge_roll", ""),
                       ("canal_hinge_speed_m_s", "")):
        if getattr(m, name) < 0:
            raise ParameterError(f"mca.{name}", f"must be >= 0{zero}, got {getattr(m, name)}")
    if m.solver not in MPC_SOLVERS.values():
        raise ParameterError("mca.solver", "must be osqp (0) or piqp (1)", tuple(MPC_SOLVERS))
    for name in ("solve_period_s", "step_s", "horizon_s", "hall_radius_m", "capability_fraction",
                 "w_perceived", "w_slack_1_m2", "eps", "max_iter"):
        if not getattr(m, name) > 0:
            raise ParameterError(f"mca.{name}", f"must be > 0, got {getattr(m, name)}")
    if m.hall_faces < 4:
        raise ParameterError("mca.hall_faces", f"must be >= 4, got {m.hall_faces}")
    if (m.hall_x_m > 0) != (m.hall_y_m > 0):
        raise ParameterError("mca.hall_x_m", "a rectangular hall needs both hall_x_m and "
                             "hall_y_m > 0 (0 and 0: the circle of hall_radius_m)")
    half = min(m.hall_x_m, m.hall_y_m) / 2 if m.hall_x_m > 0 else m.hall_radius_m
    if m.hall_margin_m >= half:
        raise ParameterError("mca.hall_margin_m", f"must be below the hall's half size {half} m")
    if m.capability_fraction > 1.0:
        raise ParameterError("mca.capability_fraction", "must be <= 1")
    if m.horizon_s < 2 * m.step_s:
        raise ParameterError("mca.horizon_s", "must cover at least two MPC steps (mca.step_s)")
    if m.solve_period_s > m.step_s:
        raise ParameterError("mca.solve_period_s", "must be <= mca.step_s")
    if not 1.0 <= m.stage_growth <= 3.0:
        raise ParameterError("mca.stage_growth", f"must be in [1, 3], got {m.stage_growth}")


def load_control_params(
    path: Path | str | None = None, overrides: Mapping[str, Any] | None = None
) -> ControlParams:
    """Load the control parameter file and apply dotted overrides (``pi.ki_ax_1_s``)."""
    path = Path(path) if path is not None else DEFAULT_CONTROL_FILE
    data = read_toml(path)
    if isinstance(data.get("mca"), dict):
        data = {**data, "mca": _named_values(data["mca"], prefix="")}
    p = ControlParams(**build_sections(data, CONTROL_SECTIONS, str(path)))
    p = replace_dotted(p, CONTROL_SECTIONS, _named_values(overrides or {}))
    _validate(p)
    return p


def static_loaded_radius_m(plant: PlantParams) -> float:
    """Lever arm of eq. (1): unloaded radius less the static tire deflection."""
    tire = load_plant_tire(plant)
    return tire.unloaded_radius_m - plant.static_wheel_load_n / tire.vertical_stiffness_n_m


def mc_cornering_stiffness_n_rad(control: ControlParams, plant: PlantParams) -> float:
    """The MC's c_alpha (N/rad, eq. 4) for the tire the plant runs on, times
    ``mc.cornering_stiffness_scale``.

    The WMDS tire (``tire.file = wmds_pac2002.tir``) keeps ``mc.cornering_stiffness_n_rad``
    (paper Table 1: 67 kN/rad). Any other file: its cornering stiffness |Kya| (4.E25) at zero
    camber and the static wheel load, at ``tire.inflation_pressure_pa``, without the plant's
    LKY scaling (that is what ``mc.cornering_stiffness_scale`` follows).
    """
    if is_default_tire(plant):
        base = control.mc.cornering_stiffness_n_rad
    else:
        base = float(cornering_stiffness(load_file_tire(plant), plant.static_wheel_load_n))
    return base * control.mc.cornering_stiffness_scale


def build_control_vector(
    control: ControlParams, plant: PlantParams, setup: Setup, *, full_scale: bool
) -> NDArray[np.float64]:
    """Flatten the control parameters for ``setup`` into the kernels' vector (indices C).

    ``full_scale``: the WMDS drives the maneuver at full scale, starting with the vehicle's
    speed (the paper's tests, washout off): braking then ends at standstill and a standing
    vehicle holds the base (:func:`wmds_service.control.feedback.full_scale_guard`).
    """
    c = np.zeros(C.N)
    c[C.FULL_SCALE] = 1.0 if full_scale else 0.0
    c[C.DT] = plant.solver.dt_s
    c[C.G] = GRAVITY_M_S2
    c[C.MASS] = plant.mass.total_mass_kg
    c[C.IZZ] = plant.mass.total_yaw_inertia_kg_m2 + 3 * plant.mass.steer_unit_yaw_inertia_kg_m2
    c[C.H_CG] = plant.geometry.cg_height_m
    pos = plant.geometry.wheel_positions_m
    for i, (wx, wy) in enumerate(pos):
        c[C.WHEEL_X + i] = wx
        c[C.WHEEL_Y + i] = wy
    c[C.R_WHEEL] = static_loaded_radius_m(plant)
    # wheel loads (Newton, 3-point support at CG height h):
    # sum Fz = m g; sum Fz x_i = -m h ax; sum Fz y_i = -m h ay
    a = np.array([[1.0, 1.0, 1.0], [p[0] for p in pos], [p[1] for p in pos]])
    c[C.LOAD_INV:C.LOAD_INV + 9] = np.linalg.inv(a).ravel()
    c[C.TC_ON] = control.tilt.enabled
    c[C.TC_RATE] = control.tilt.max_rate_rad_s
    c[C.TC_ACC] = control.tilt.max_acc_rad_s2
    c[C.TC_MAX] = control.tilt.max_angle_rad
    c[C.WO_ON] = control.washout.enabled
    c[C.WO_KV] = 1.0 / control.washout.tau_v_s
    c[C.WO_KD] = 1.0 / control.washout.tau_d_s**2
    c[C.DYNAMIC] = 1.0 if setup.dynamic_mc else 0.0
    c[C.C_ALPHA] = mc_cornering_stiffness_n_rad(control, plant)
    c[C.MU_LIM] = control.mc.friction_limit
    c[C.V_STAND] = control.mc.standstill_speed_m_s
    c[C.F_HOLD] = control.mc.hold_force_n
    c[C.ALLOC_IT] = control.mc.allocation_iterations
    c[C.ALLOC_WNORM] = control.mc.allocation_weight_norm
    c[C.ROOT_TOL] = control.mc.root_tolerance_rad
    c[C.ROOT_MODE] = control.mc.root_finder
    c[C.ROOT_STEP] = control.mc.discrete_step_rad
    c[C.STATE_SRC] = control.mc.state_source
    c[C.T_PRED] = control.mc.prediction_horizon_s
    c[C.YAW_KP] = control.yaw.orientation_kp_1_s2
    c[C.YAW_KD] = control.yaw.orientation_kd_1_s
    c[C.V_STOP] = control.mc.stop_speed_m_s
    c[C.V_LOW] = control.mc.low_speed_m_s
    c[C.SLIP_MODEL] = control.mc.slip_model
    c[C.TIRE_OFFSET_FF] = control.mc.tire_offset_feedforward
    c[C.STEER_LAG_K] = control.mc.steer_lag_gain
    c[C.STEER_LAG_LIM] = control.mc.steer_lag_limit_rad
    c[C.MISALIGN_JERK] = control.mc.crawl_misalign_jerk_m_s3
    c[C.MISALIGN_FADE] = control.mc.crawl_misalign_fade_m_s
    ob = control.observer
    c[C.OBS_ACC_STD] = ob.imu_accel_std_m_s2
    c[C.OBS_GYRO_STD] = ob.imu_gyro_std_rad_s
    c[C.OBS_ACC_WALK] = ob.accel_bias_walk_m_s2_sqrt_s
    c[C.OBS_GYRO_WALK] = ob.gyro_bias_walk_rad_s_sqrt_s
    c[C.OBS_ODO_STD] = ob.odometry_std_m_s
    c[C.OBS_ODO_SLIP] = ob.odometry_slip_ratio
    c[C.OBS_SIDE_SLIP] = ob.side_slip_measurement
    c[C.OBS_LAT_STD] = ob.lateral_std_m_s
    c[C.OBS_LAT_SLIP] = ob.lateral_slip_ratio
    c[C.OBS_ACC_BIAS0] = ob.initial_accel_bias_std_m_s2
    c[C.OBS_GYRO_BIAS0] = ob.initial_gyro_bias_std_rad_s
    tire = load_plant_tire(plant)
    c[C.R0_TIRE] = tire.unloaded_radius_m
    c[C.K_TIRE] = tire.vertical_stiffness_n_m
    c[C.RR_COEF] = (rolling_resistance_lever_m(tire, plant.static_wheel_load_n)
                    if control.mc.rolling_resistance_feedforward else 0.0)
    c[C.CLOSED] = 1.0 if setup.closed_loop else 0.0
    pi = control.pi
    c[C.KP_AX], c[C.KP_AY], c[C.KP_YAW] = pi.kp_ax, pi.kp_ay, pi.kp_yaw
    c[C.KI_AX], c[C.KI_AY], c[C.KI_YAW] = pi.ki_ax_1_s, pi.ki_ay_1_s, pi.ki_yaw_1_s
    c[C.ILIM_A] = pi.integrator_limit_m_s2
    c[C.ILIM_YAW] = pi.integrator_limit_rad_s2
    c[C.KI_V_FULL] = pi.ki_full_speed_m_s
    c[C.KI_V_FULL_MPC] = pi.ki_full_speed_mpc_m_s
    c[C.REALIGN_RAD] = pi.realign_angle_rad
    c[C.REALIGN_LEAK_S] = pi.realign_leak_s
    c[C.SPIN_DAMP] = control.mc.spin_damping_n_s_m
    c[C.SPIN_DAMP_V] = control.mc.spin_damping_speed_m_s
    c[C.STEER_JERK] = control.mc.steer_jerk_limit_m_s3
    c[C.SIGMA_Y] = control.mc.relaxation_length_m
    c[C.MCA_MODE] = control.mca.mode
    return c


def get_setup(name: str) -> Setup:
    from wmds_service.errors import InputError

    if name not in SETUPS:
        raise InputError("setup", f"unknown setup '{name}'", tuple(SETUPS))
    return SETUPS[name]
