"""Plant parameters: immutable, typed, SI units, each with its source (``data/wmds_default.toml``).

``load_plant_params()`` reads the default parameter set (or another file), applies dotted
overrides such as ``{"tire.cornering_stiffness_scale": 0.6}``, and rejects unknown sections and
keys with a message listing the valid ones. Derived values (wheel positions, point masses,
static loads) are properties, never stored.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plant.resources import package_path

GRAVITY_M_S2 = 9.80665
DEFAULT_PARAMS_FILE = package_path("plant", "data", "wmds_default.toml")


class ParameterError(ValueError):
    """A parameter file or override is invalid (``key``: dotted key, ``choices``: valid keys)."""

    def __init__(self, key: str, message: str, choices: tuple[str, ...] = ()) -> None:
        self.key = key
        self.message = message
        self.choices = choices
        text = f"parameter '{key}': {message}"
        if choices:
            text += f" (valid: {', '.join(choices)})"
        super().__init__(text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Geometry:
    """WMDS geometry (paper Table 2). Wheel 0 points along +x, wheels 1, 2 at +-120 deg."""

    edge_length_m: float = 2.54
    cg_height_m: float = 0.48

    @property
    def wheel_circumradius_m(self) -> float:
        return self.edge_length_m / math.sqrt(3.0)

    @property
    def wheel_positions_m(self) -> tuple[tuple[float, float], ...]:
        """(x, y) of each wheel's vertical steer axis in the platform frame, CG at the origin."""
        r = self.wheel_circumradius_m
        return tuple(
            (r * math.cos(2.0 * math.pi * i / 3.0), r * math.sin(2.0 * math.pi * i / 3.0))
            for i in range(3)
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Mass:
    """Mass model (paper §3.3.2, Table 2): point masses in the centre and in each wheel centre."""

    total_mass_kg: float = 1200.0
    total_yaw_inertia_kg_m2: float = 945.0
    steer_unit_yaw_inertia_kg_m2: float = 1.09
    unsprung_mass_kg: float = 15.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Tire:
    """Tire selection and the plant's wheel-level tire treatment."""

    file: str = "wmds_pac2002.tir"
    inflation_pressure_pa: float = 0.0  # MF 6.x: 0 = the file's INFLPRES
    cornering_stiffness_scale: float = 1.0
    friction_scale: float = 1.0
    wheel_spin_inertia_kg_m2: float = 0.35
    low_speed_fade_m_s: float = 1.0
    low_speed_damping_long_n_s_m: float = 2000.0
    low_speed_damping_lat_n_s_m: float = 8000.0
    bore_contact_radius_m: float = 0.04
    bore_rate_scale_rad_s: float = 0.05


@dataclass(frozen=True, slots=True, kw_only=True)
class Chassis:
    """Body spring and damper per wheel (paper §3.3.3)."""

    body_spring_n_m: float = 25000.0
    body_damper_n_s_m: float = 2500.0


@dataclass(frozen=True, slots=True, kw_only=True)
class DriveMotor:
    """Drive motor and its current loop (paper Table 3, §3.3.4)."""

    resistance_ohm: float = 0.019
    inductance_h: float = 0.00018
    torque_constant_nm_a: float = 0.673
    max_hub_torque_nm: float = 1125.0
    gear_ratio: float = 5.0
    bus_voltage_v: float = 600.0
    current_loop_bandwidth_hz: float = 80.0

    @property
    def max_current_a(self) -> float:
        return self.max_hub_torque_nm / (self.gear_ratio * self.torque_constant_nm_a)


@dataclass(frozen=True, slots=True, kw_only=True)
class SteerMotor:
    """Steer motor and its current loop (paper Table 3 machine; gear and limit assumed)."""

    resistance_ohm: float = 0.019
    inductance_h: float = 0.00018
    torque_constant_nm_a: float = 0.673
    max_steer_torque_nm: float = 400.0
    gear_ratio: float = 10.0
    bus_voltage_v: float = 600.0
    current_loop_bandwidth_hz: float = 80.0

    @property
    def max_current_a(self) -> float:
        return self.max_steer_torque_nm / (self.gear_ratio * self.torque_constant_nm_a)


@dataclass(frozen=True, slots=True, kw_only=True)
class SteerServo:
    """Steer position servo (PID, derivative on measurement) and bearing friction."""

    natural_frequency_hz: float = 6.0
    damping_ratio: float = 0.9
    integral_time_s: float = 0.2
    bearing_coulomb_nm: float = 2.0
    bearing_viscous_nm_s_rad: float = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class Sensors:
    """IMU at the CG and wheel encoders: seeded white noise plus constant bias."""

    imu_accel_noise_std_m_s2: float = 0.0
    imu_accel_bias_x_m_s2: float = 0.0
    imu_accel_bias_y_m_s2: float = 0.0
    imu_gyro_noise_std_rad_s: float = 0.0
    imu_gyro_bias_rad_s: float = 0.0
    imu_yaw_acc_noise_std_rad_s2: float = 0.0
    encoder_noise_std_rad_s: float = 0.0
    seed: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Solver:
    """Fixed-step integration (paper §3.3.6: 1 ms)."""

    dt_s: float = 0.001


@dataclass(frozen=True, slots=True, kw_only=True)
class PlantParams:
    """The whole plant parameter set."""

    geometry: Geometry = Geometry()
    mass: Mass = Mass()
    tire: Tire = Tire()
    chassis: Chassis = Chassis()
    drive_motor: DriveMotor = DriveMotor()
    steer_motor: SteerMotor = SteerMotor()
    steer_servo: SteerServo = SteerServo()
    sensors: Sensors = Sensors()
    solver: Solver = Solver()

    # --- derived mass model (SPEC §2): the wheel point masses carry all of the yaw inertia
    @property
    def wheel_unit_mass_kg(self) -> float:
        r = self.geometry.wheel_circumradius_m
        return self.mass.total_yaw_inertia_kg_m2 / (3.0 * r * r)

    @property
    def central_mass_kg(self) -> float:
        return self.mass.total_mass_kg - 3.0 * self.wheel_unit_mass_kg

    @property
    def sprung_mass_kg(self) -> float:
        return self.mass.total_mass_kg - 3.0 * self.mass.unsprung_mass_kg

    @property
    def sprung_roll_inertia_kg_m2(self) -> float:
        """Roll (= pitch) inertia of the sprung wheel point masses about the CG.

        Three equal masses evenly spaced on a circle: I_xx = I_yy = sum(m r^2) / 2.
        """
        r = self.geometry.wheel_circumradius_m
        return 3.0 * (self.wheel_unit_mass_kg - self.mass.unsprung_mass_kg) * r * r / 2.0

    def sprung_cg_height_m(self, unsprung_cg_height_m: float) -> float:
        """Sprung CG height such that the whole WMDS has its CG at ``geometry.cg_height_m``."""
        m = self.mass.total_mass_kg
        mu = 3.0 * self.mass.unsprung_mass_kg
        return (m * self.geometry.cg_height_m - mu * unsprung_cg_height_m) / (m - mu)

    @property
    def static_wheel_load_n(self) -> float:
        return self.mass.total_mass_kg * GRAVITY_M_S2 / 3.0


_SECTION_TYPES: dict[str, type] = {
    "geometry": Geometry, "mass": Mass, "tire": Tire, "chassis": Chassis,
    "drive_motor": DriveMotor, "steer_motor": SteerMotor, "steer_servo": SteerServo,
    "sensors": Sensors, "solver": Solver,
}


def parameter_keys() -> tuple[str, ...]:
    """All dotted keys of the plant parameter set, e.g. ``tire.cornering_stiffness_scale``."""
    return section_keys(_SECTION_TYPES)


def section_keys(section_types: Mapping[str, type]) -> tuple[str, ...]:
    """Dotted ``section.key`` names of a sectioned parameter set."""
    return tuple(
        f"{sec}.{f.name}" for sec, cls in section_types.items() for f in dataclasses.fields(cls)
    )


def _coerce(key: str, field_type: Any, value: Any) -> Any:
    if field_type in (float, "float"):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(key, f"expected a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ParameterError(key, f"must be finite, got {value!r}")
        return v
    if field_type in (int, "int"):
        if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
            raise ParameterError(key, f"expected an integer, got {value!r}")
        return int(value)
    if field_type in (str, "str"):
        if not isinstance(value, str):
            raise ParameterError(key, f"expected a string, got {value!r}")
        return value
    raise ParameterError(key, f"unsupported type {field_type!r}")


def build_sections(
    data: Mapping[str, Any], section_types: Mapping[str, type], source: str
) -> dict[str, Any]:
    """Typed section objects from ``{section: {key: value}}``; unknown names fail."""
    sections: dict[str, Any] = {}
    for sec, values in data.items():
        if sec not in section_types:
            raise ParameterError(sec, f"unknown section in {source}", tuple(section_types))
        cls = section_types[sec]
        fields = {f.name: f.type for f in dataclasses.fields(cls)}
        if not isinstance(values, Mapping):
            raise ParameterError(sec, f"expected a table in {source}")
        kwargs = {}
        for key, value in values.items():
            if key not in fields:
                raise ParameterError(
                    f"{sec}.{key}", f"unknown key in {source}", tuple(f"{sec}.{k}" for k in fields)
                )
            kwargs[key] = _coerce(f"{sec}.{key}", fields[key], value)
        sections[sec] = cls(**kwargs)
    return sections


def replace_dotted(
    params: Any, section_types: Mapping[str, type], overrides: Mapping[str, Any]
) -> Any:
    """A copy of a sectioned parameter object with dotted-key overrides applied."""
    valid = section_keys(section_types)
    changes: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        if key not in valid:
            raise ParameterError(key, "unknown parameter", valid)
        sec, name = key.split(".")
        ftype = {f.name: f.type for f in dataclasses.fields(section_types[sec])}[name]
        changes.setdefault(sec, {})[name] = _coerce(key, ftype, value)
    new = params
    for sec, kw in changes.items():
        new = dataclasses.replace(new, **{sec: dataclasses.replace(getattr(new, sec), **kw)})
    return new


def read_toml(path: Path) -> dict[str, Any]:
    """Read a TOML parameter file; a syntax error names the file."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(str(path), f"not valid TOML: {exc}") from exc


def _validate(p: PlantParams) -> None:
    positive = [
        "geometry.edge_length_m", "geometry.cg_height_m", "mass.total_mass_kg",
        "mass.total_yaw_inertia_kg_m2", "mass.steer_unit_yaw_inertia_kg_m2",
        "mass.unsprung_mass_kg", "tire.cornering_stiffness_scale", "tire.friction_scale",
        "tire.wheel_spin_inertia_kg_m2", "tire.low_speed_fade_m_s",
        "chassis.body_spring_n_m", "drive_motor.resistance_ohm", "drive_motor.inductance_h",
        "drive_motor.torque_constant_nm_a", "drive_motor.max_hub_torque_nm",
        "drive_motor.gear_ratio", "drive_motor.bus_voltage_v",
        "drive_motor.current_loop_bandwidth_hz", "steer_motor.resistance_ohm",
        "steer_motor.inductance_h", "steer_motor.torque_constant_nm_a",
        "steer_motor.max_steer_torque_nm", "steer_motor.gear_ratio",
        "steer_motor.bus_voltage_v", "steer_motor.current_loop_bandwidth_hz",
        "steer_servo.natural_frequency_hz", "steer_servo.damping_ratio",
        "steer_servo.integral_time_s", "tire.bore_rate_scale_rad_s", "solver.dt_s",
    ]
    for key in positive:
        sec, name = key.split(".")
        if getattr(getattr(p, sec), name) <= 0.0:
            raise ParameterError(key, f"must be > 0, got {getattr(getattr(p, sec), name)}")
    for key in parameter_keys():
        sec, name = key.split(".")
        v = getattr(getattr(p, sec), name)
        if isinstance(v, float) and v < 0.0 and "bias" not in name:
            raise ParameterError(key, f"must be >= 0, got {v}")
    # a platform, not a point: below this the derived wheel-unit masses lose their meaning
    # (and m / r^2 overflows); above it no hall holds it (bounds: assumption)
    if not 0.3 <= p.geometry.edge_length_m <= 20.0:
        raise ParameterError("geometry.edge_length_m",
                             f"must be within 0.3 .. 20 m, got {p.geometry.edge_length_m}")
    if p.central_mass_kg <= 0.0:
        raise ParameterError(
            "mass.total_yaw_inertia_kg_m2",
            f"wheel point masses ({3 * p.wheel_unit_mass_kg:.1f} kg) exceed the total mass",
        )
    if p.wheel_unit_mass_kg <= p.mass.unsprung_mass_kg:
        raise ParameterError("mass.unsprung_mass_kg", "must be below the wheel-unit point mass")
    if p.solver.dt_s > 0.01:
        raise ParameterError("solver.dt_s", f"must be <= 0.01 s, got {p.solver.dt_s}")


def build_plant_params(
    data: Mapping[str, Mapping[str, Any]], *, source: str = "<dict>"
) -> PlantParams:
    """Build :class:`PlantParams` from nested ``{section: {key: value}}``; unknown keys fail."""
    params = PlantParams(**build_sections(data, _SECTION_TYPES, source))
    _validate(params)
    return params


def load_plant_params(
    path: Path | str | None = None, overrides: Mapping[str, Any] | None = None
) -> PlantParams:
    """Load a plant parameter file (default: the paper's WMDS) and apply dotted overrides.

    Parameters
    ----------
    path : path, optional
        TOML parameter file; default ``plant/data/wmds_default.toml``.
    overrides : mapping of str to number or str, optional
        Dotted keys, e.g. ``{"tire.cornering_stiffness_scale": 0.6}``.
    """
    path = Path(path) if path is not None else DEFAULT_PARAMS_FILE
    base = build_plant_params(read_toml(path), source=str(path))
    return apply_overrides(base, overrides or {})


def apply_overrides(params: PlantParams, overrides: Mapping[str, Any]) -> PlantParams:
    """A copy of ``params`` with dotted-key overrides applied and validated."""
    new = replace_dotted(params, _SECTION_TYPES, overrides)
    _validate(new)
    return new
