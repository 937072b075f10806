"""Plant physical invariants: static and Newton wheel loads, drive and coast-down against
Newton's law, steady cornering, standstill, infinite steer, plain vs compiled, the loader.

Every reference value is computed here from the geometry and the tire file, not read back
from the plant's parameter vector: the point is to catch a kernel that disagrees with physics.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from plant import _jit
from plant.layout import NOISE, U, X, Y
from plant.model import build_plant_vector, initial_state, run_plant
from plant.params import ParameterError, PlantParams, build_plant_params, load_plant_params
from plant.plant_tire import load_plant_tire
from plant.tire import TireParameters, rolling_resistance_moment

REPO = Path(__file__).resolve().parents[2]

# independent reference values (paper Table 2), not taken from the code under test
G = 9.80665
MASS_KG = 1200.0
YAW_INERTIA_KG_M2 = 945.0
CG_HEIGHT_M = 0.48
EDGE_M = 2.54
CIRCUMRADIUS_M = EDGE_M / math.sqrt(3.0)
# wheel 0 on +x, wheels 1, 2 at +-120 deg (paper Fig. 4)
WHEEL_XY = CIRCUMRADIUS_M * np.array(
    [[math.cos(2 * math.pi * i / 3), math.sin(2 * math.pi * i / 3)] for i in range(3)])
STATIC_LOAD_N = MASS_KG * G / 3.0
HUB_TORQUE_LIMIT_NM = 1125.0  # paper Table 3
UNSPRUNG_KG = 15.0  # plant/data/wmds_default.toml (per wheel)
DT = 0.001


@pytest.fixture(scope="module")
def params() -> PlantParams:
    return load_plant_params()


@pytest.fixture(scope="module")
def tire(params: PlantParams) -> TireParameters:
    return load_plant_tire(params)


@pytest.fixture(scope="module")
def vectors(params: PlantParams, tire: TireParameters) -> tuple[np.ndarray, np.ndarray]:
    return build_plant_vector(params), tire.as_array()


def _run(
    vectors: tuple[np.ndarray, np.ndarray], x0: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    p, tp = vectors
    u = np.ascontiguousarray(u, dtype=np.float64)
    return run_plant(x0, u, np.zeros((u.shape[0], NOISE.N)), p, tp)


def _loaded_radius(tire: TireParameters, fz: np.ndarray) -> np.ndarray:
    """The plant's lever arm of the tire force: R0 - Fz / kz."""
    return tire.unloaded_radius_m - fz / tire.vertical_stiffness_n_m


def _newton_loads(ax: float, ay: float, pitch: float, roll: float) -> np.ndarray:
    """Three-point support at CG height h under CG acceleration (ax, ay), platform frame:
    sum Fz = m g, sum Fz x_i = -m h ax, sum Fz y_i = -m h ay, plus the horizontal shift of
    the sprung body's CG when it pitches (nose down +: CG moves +x by h_s theta) or rolls
    (left side up +: CG moves -y by h_s phi)."""
    m_s = MASS_KG - 3.0 * UNSPRUNG_KG
    # whole CG at 0.48 m with the unsprung masses at the wheel centre (R0 = 0.15 m)
    h_s = (MASS_KG * CG_HEIGHT_M - 3.0 * UNSPRUNG_KG * 0.15) / m_s
    a = np.vstack([np.ones(3), WHEEL_XY[:, 0], WHEEL_XY[:, 1]])
    b = np.array([
        MASS_KG * G,
        -MASS_KG * CG_HEIGHT_M * ax + m_s * G * h_s * pitch,
        -MASS_KG * CG_HEIGHT_M * ay - m_s * G * h_s * roll,
    ])  # fmt: skip
    return np.linalg.solve(a, b)


# --------------------------------------------------------------------------- at rest
def test_static_wheel_loads(vectors: tuple[np.ndarray, np.ndarray], params: PlantParams) -> None:
    xs, ys = _run(vectors, initial_state(params), np.zeros((2000, U.N)))
    fz = ys[-1, Y.FZ:Y.FZ + 3]
    dev = np.abs(fz / STATIC_LOAD_N - 1.0)
    print(f"static loads {fz} N, max deviation from m g / 3 {dev.max():.2e}, "
          f"sum {fz.sum():.3f} N vs m g {MASS_KG * G:.3f} N")
    assert np.all(dev < 5e-3)
    assert abs(fz.sum() / (MASS_KG * G) - 1.0) < 5e-3


def test_at_rest_no_nan_and_settles(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> None:
    xs, ys = _run(vectors, initial_state(params), np.zeros((10_000, U.N)))
    assert np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))
    speed = np.hypot(xs[:, X.VEL_X], xs[:, X.VEL_Y])
    # whatever happens in the first second, the last 5 s are at rest
    assert speed[5000:].max() < 1e-4
    assert np.abs(xs[5000:, X.YAW_RATE]).max() < 1e-4


def test_at_rest_stays_at_rest(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> None:
    xs, ys = _run(vectors, initial_state(params), np.zeros((10_000, U.N)))
    speed = np.hypot(xs[:, X.VEL_X], xs[:, X.VEL_Y])
    print(f"at rest: peak speed {speed.max():.2e} m/s, tire Fy at step 0 {ys[0, Y.FY:Y.FY + 3]}")
    assert np.all(np.isfinite(xs))
    assert speed.max() < 1e-4


# --------------------------------------------------------------------------- straight drive
DRIVE_TORQUE_NM = 200.0


@pytest.fixture(scope="module")
def drive(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> tuple[np.ndarray, np.ndarray]:
    u = np.zeros((3000, U.N))
    u[:, U.HUB_TORQUE:U.HUB_TORQUE + 3] = DRIVE_TORQUE_NM
    return _run(vectors, initial_state(params), u)


def test_drive_acceleration_matches_newton(
    drive: tuple[np.ndarray, np.ndarray], tire: TireParameters, params: PlantParams
) -> None:
    xs, ys = drive
    k = 2500
    ax = ys[k, Y.IMU_AX]
    assert np.ptp(ys[k - 100:k + 100, Y.IMU_AX]) < 1e-3 * ax, "ax not steady at the sample"
    fz = ys[k, Y.FZ:Y.FZ + 3]
    r = _loaded_radius(tire, fz)
    vx = xs[k, X.VEL_X]
    tp = tire.as_array()
    m_y = np.array([rolling_resistance_moment(tp, fz[i], ys[k, Y.FX + i], vx) for i in range(3)])
    j = params.tire.wheel_spin_inertia_kg_m2
    hub = ys[k, Y.HUB_TORQUE:Y.HUB_TORQUE + 3]
    np.testing.assert_allclose(hub, DRIVE_TORQUE_NM, rtol=1e-6)
    # wheel: J w' = M + My - Fx r with w' = ax / r (steady slip); platform: m ax = sum Fx
    a_newton = (np.sum(hub / r) - np.sum(np.abs(m_y) / r)) / (MASS_KG + np.sum(j / r**2))
    # The naive 3 M / (0.15 m * m) = 3.33 m/s^2 is ~6 % low: the lever arm is the loaded
    # radius (0.15 - 3923 N / 200 kN/m = 0.130 m, +15 %) and the three wheels' spin inertia
    # adds 3 J / r^2 = 62 kg to the 1200 kg (-5 %); rolling resistance takes another 1 %.
    a_naive = 3.0 * DRIVE_TORQUE_NM / (0.15 * MASS_KG)
    print(f"drive: ax {ax:.5f} m/s^2, Newton {a_newton:.5f} (rel {ax / a_newton - 1:+.2e}), "
          f"naive {a_naive:.5f} (rel {a_naive / ax - 1:+.2e})")
    assert ax == pytest.approx(a_newton, rel=0.02)


def test_drive_loads_match_newton(drive: tuple[np.ndarray, np.ndarray]) -> None:
    xs, ys = drive
    k = 2500
    fz = ys[k, Y.FZ:Y.FZ + 3]
    ref = _newton_loads(ys[k, Y.IMU_AX], ys[k, Y.IMU_AY], xs[k, X.PITCH], xs[k, X.ROLL])
    err = np.abs(fz - ref) / STATIC_LOAD_N
    print(f"drive loads {fz} N vs Newton {ref} N: max error {err.max():.2e} of static load")
    assert fz[0] < STATIC_LOAD_N - 500.0, "the front wheel should unload under acceleration"
    assert np.all(err < 0.02)


def test_hub_torque_saturates_at_limit(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> None:
    u = np.zeros((80, U.N))
    u[:, U.HUB_TORQUE:U.HUB_TORQUE + 3] = 2000.0
    xs, ys = _run(vectors, initial_state(params), u)
    hub = ys[:, Y.HUB_TORQUE:Y.HUB_TORQUE + 3]
    # the wheels spin up (traction limit ~4 kN x 0.13 m << 1125 N m); by ~90 ms the back-EMF
    # reaches the bus voltage, so the limit is checked on the plateau before that
    settled = hub[40:80]
    print(f"saturated hub torque over 40..80 ms: {settled.min():.3f} .. {settled.max():.3f} N m")
    np.testing.assert_allclose(settled, HUB_TORQUE_LIMIT_NM, rtol=5e-3)
    assert hub[20:].max() < HUB_TORQUE_LIMIT_NM * 1.005


# --------------------------------------------------------------------------- steady circle
CIRCLE_SPEED_M_S = 10.0
CIRCLE_RADIUS_M = 25.0


@pytest.fixture(scope="module")
def circle(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> tuple[np.ndarray, np.ndarray]:
    v, radius = CIRCLE_SPEED_M_S, CIRCLE_RADIUS_M
    yaw_rate = v / radius
    # each wheel tangent to its own circle about the centre (0, R) in the platform frame:
    # direction perpendicular to (x_i, y_i - R), computed here by hand
    steer = np.array([math.atan2(wx, radius - wy) for wx, wy in WHEEL_XY])
    x0 = initial_state(params, speed_m_s=v, yaw_rate_rad_s=yaw_rate)
    # initial_state steers along the wheel velocity less the ply-steer free-rolling slip
    np.testing.assert_allclose(x0[X.DELTA:X.DELTA + 3], steer, atol=2e-3)
    # P speed controller on 50 ms chunks (hub torque ~11 N m holds 10 m/s)
    chunk, n_chunks = 50, 240
    xs_all, ys_all = [x0[None, :]], []
    x = x0
    for _ in range(n_chunks):
        u = np.zeros((chunk, U.N))
        speed = math.hypot(x[X.VEL_X], x[X.VEL_Y])
        u[:, U.HUB_TORQUE:U.HUB_TORQUE + 3] = 11.0 + 200.0 * (v - speed)
        u[:, U.STEER_ANGLE:U.STEER_ANGLE + 3] = steer
        xs, ys = _run(vectors, x, u)
        xs_all.append(xs[1:])
        ys_all.append(ys)
        x = xs[-1]
    return np.concatenate(xs_all), np.concatenate(ys_all)


def _fit_circle(xy: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares (Kasa) circle through points (n, 2): radius, centre."""
    a = np.c_[2.0 * xy, np.ones(len(xy))]
    sol = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    centre = sol[:2]
    return float(math.sqrt(sol[2] + centre @ centre)), centre


def test_steady_circle_lateral_acceleration(circle: tuple[np.ndarray, np.ndarray]) -> None:
    xs, ys = circle
    assert np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))
    k = len(ys) - 1
    radius, _ = _fit_circle(xs[-3000:, [X.POS_X, X.POS_Y]])
    v = math.hypot(xs[k, X.VEL_X], xs[k, X.VEL_Y])
    ay = ys[k, Y.IMU_AY]
    a_total = math.hypot(ys[k, Y.IMU_AX], ay)
    assert np.ptp(ys[-2000:, Y.IMU_AY]) < 1e-3 * ay, "not a steady circle"
    print(f"circle: v {v:.4f} m/s, fitted R {radius:.4f} m, ay {ay:.5f} vs v^2/R "
          f"{v * v / radius:.5f} (rel {ay / (v * v / radius) - 1:+.2e}), v^2/25 {v * v / 25:.5f}")
    assert abs(v - CIRCLE_SPEED_M_S) < 0.05
    assert radius == pytest.approx(CIRCLE_RADIUS_M, rel=0.01)
    assert ay == pytest.approx(v * v / radius, rel=0.03)
    assert ay == pytest.approx(v * v / CIRCLE_RADIUS_M, rel=0.03)
    # the whole horizontal acceleration is centripetal: |a| = v^2 / R = v r
    assert a_total == pytest.approx(v * v / radius, rel=1e-3)
    assert a_total == pytest.approx(v * xs[k, X.YAW_RATE], rel=1e-3)


def test_steady_circle_loads_match_newton(circle: tuple[np.ndarray, np.ndarray]) -> None:
    xs, ys = circle
    k = len(ys) - 1
    fz = ys[k, Y.FZ:Y.FZ + 3]
    ref = _newton_loads(ys[k, Y.IMU_AX], ys[k, Y.IMU_AY], xs[k, X.PITCH], xs[k, X.ROLL])
    err = np.abs(fz - ref) / STATIC_LOAD_N
    print(f"circle loads {fz} N vs Newton {ref} N: max error {err.max():.2e} of static load")
    assert abs(fz.sum() / (MASS_KG * G) - 1.0) < 1e-3
    # a left turn loads the right-hand wheel (2, y < 0) and unloads the left (1, y > 0)
    assert fz[2] > fz[1] + 1000.0
    assert np.all(err < 0.02)


# --------------------------------------------------------------------------- coast-down
@pytest.fixture(scope="module")
def coast(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> tuple[np.ndarray, np.ndarray]:
    # 3 m/s at ~0.107 m/s^2 needs ~28 s to stop: 40 s covers the stop and 10 s at rest
    return _run(vectors, initial_state(params, speed_m_s=3.0), np.zeros((40_000, U.N)))


def test_coast_down_deceleration_is_rolling_resistance(
    coast: tuple[np.ndarray, np.ndarray], tire: TireParameters, params: PlantParams
) -> None:
    xs, ys = coast
    tp = tire.as_array()
    j = params.tire.wheel_spin_inertia_kg_m2
    for k in (2000, 5000, 10_000):
        fz = ys[k, Y.FZ:Y.FZ + 3]
        r = _loaded_radius(tire, fz)
        vx = xs[k, X.VEL_X]
        m_y = np.array([rolling_resistance_moment(tp, fz[i], 0.0, vx) for i in range(3)])
        decel = np.sum(np.abs(m_y) / r) / (MASS_KG + np.sum(j / r**2))
        print(f"coast-down at {vx:.3f} m/s: decel {-ys[k, Y.IMU_AX]:.6f} m/s^2, rolling "
              f"resistance {decel:.6f} (rel {-ys[k, Y.IMU_AX] / decel - 1:+.2e})")
        assert -ys[k, Y.IMU_AX] == pytest.approx(decel, rel=0.05)
        # QSY1 = 0.01: My = R0 Fz 0.01 independent of speed here
        assert decel == pytest.approx(
            3 * 0.15 * STATIC_LOAD_N * 0.01 / 0.1304 / (MASS_KG + 3 * j / 0.1304**2), rel=0.01)


def test_coast_down_through_standstill_stays_finite(coast: tuple[np.ndarray, np.ndarray]) -> None:
    xs, ys = coast
    assert np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))
    speed = np.hypot(xs[:, X.VEL_X], xs[:, X.VEL_Y])
    stopped = np.flatnonzero(speed < 1e-3)
    assert stopped.size, f"never stopped, final speed {speed[-1]}"
    k_stop = int(stopped[0])
    print(f"coast-down: speed < 1 mm/s at {k_stop * DT:.2f} s; max |kappa'| "
          f"{np.abs(ys[:, Y.KAPPA:Y.KAPPA + 3]).max():.2e}, max |alpha'| "
          f"{np.abs(ys[:, Y.ALPHA:Y.ALPHA + 3]).max():.2e}")
    assert k_stop < 35_000
    assert speed[k_stop:].max() < 1e-3
    assert np.all(xs[k_stop:, X.VEL_X] > -1e-3), "rolled backward through zero"
    assert np.abs(ys[:, Y.KAPPA:Y.KAPPA + 3]).max() < 0.02
    assert np.abs(ys[:, Y.ALPHA:Y.ALPHA + 3]).max() < 0.02
    assert np.abs(ys[:, Y.FX:Y.FX + 3]).max() < 200.0
    assert np.abs(ys[:, Y.FY:Y.FY + 3]).max() < 200.0


# --------------------------------------------------------------------------- infinite steer
def test_infinite_steer_follows_ramp_without_wrap(
    vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> None:
    n = 10_000
    t = np.arange(n) * DT
    target = 4.0 * math.pi * np.minimum(t / 8.0, 1.0)
    u = np.zeros((n, U.N))
    u[:, U.STEER_ANGLE:U.STEER_ANGLE + 3] = target[:, None]
    xs, ys = _run(vectors, initial_state(params), u)
    delta = xs[:, X.DELTA:X.DELTA + 3]
    assert np.all(np.isfinite(delta))
    step = np.abs(np.diff(delta, axis=0)).max()
    final = delta[-1] - 4.0 * math.pi
    print(f"steer ramp to 4 pi: final error {final} rad, max step {step:.2e} rad, max "
          f"lag {np.abs(delta[:8000] - target[:8000, None]).max():.3f} rad")
    assert np.all(np.abs(final) < 0.02)
    # the ramp is pi/2 rad/s = 1.6 mrad per step; a wrap would show as a 2 pi jump
    assert step < 0.01
    assert np.abs(delta[:8000] - target[:8000, None]).max() < 0.3


# --------------------------------------------------------------------------- plain vs compiled
_PLANT_SCRIPT = """
import sys
import numpy as np
from plant import _jit
from plant.layout import NOISE, U
from plant.model import build_plant_vector, initial_state, run_plant
from plant.params import load_plant_params
from plant.plant_tire import load_plant_tire
u = np.load(sys.argv[1])
params = load_plant_params()
x0 = initial_state(params, speed_m_s=2.0, yaw_rate_rad_s=0.1)
xs, ys = run_plant(x0, u, np.zeros((u.shape[0], NOISE.N)), build_plant_vector(params),
                   load_plant_tire(params).as_array())
np.save(sys.argv[2], np.concatenate([xs[1:], ys], axis=1))
print(_jit.JIT_ENABLED)
"""


def _other_path(script: str, args: list[str]) -> str:
    """Run ``script`` on the other kernel path (plain if this process is compiled)."""
    env = dict(os.environ)
    env["WMDS_NO_JIT"] = "1" if _jit.JIT_ENABLED else "0"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    result = subprocess.run(
        [sys.executable, "-c", script, *args], cwd=REPO, env=env, capture_output=True,
        text=True, timeout=600, check=False,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout.strip().splitlines()[-1]


def test_plain_and_compiled_plant_agree(
    tmp_path: Path, vectors: tuple[np.ndarray, np.ndarray], params: PlantParams
) -> None:
    n = 200
    t = np.arange(n) * DT
    u = np.zeros((n, U.N))
    u[:, U.HUB_TORQUE:U.HUB_TORQUE + 3] = [300.0, -150.0, 80.0]
    u[:, U.STEER_ANGLE:U.STEER_ANGLE + 3] = np.c_[0.3 * t, -0.2 + 0 * t, np.sin(5 * t)]
    np.save(tmp_path / "u.npy", u)
    jit_other = _other_path(_PLANT_SCRIPT, [str(tmp_path / "u.npy"), str(tmp_path / "o.npy")])
    assert jit_other == str(not _jit.JIT_ENABLED)
    theirs = np.load(tmp_path / "o.npy")
    x0 = initial_state(params, speed_m_s=2.0, yaw_rate_rad_s=0.1)
    xs, ys = _run(vectors, x0, u)
    mine = np.concatenate([xs[1:], ys], axis=1)
    assert np.all(np.isfinite(mine))
    assert np.abs(mine[:, X.N + Y.FY:X.N + Y.FY + 3]).max() > 10.0, "commands did nothing"
    diff = np.abs(mine - theirs) / (1.0 + np.abs(theirs))
    print(f"plant plain vs compiled: max |diff| / (1 + |value|) = {diff.max():.2e}")
    np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- parameters
def test_unknown_override_lists_valid_keys() -> None:
    with pytest.raises(ParameterError) as info:
        load_plant_params(overrides={"tire.cornering_stiffnes_scale": 0.6})
    msg = str(info.value)
    assert "tire.cornering_stiffnes_scale" in msg
    assert "tire.cornering_stiffness_scale" in msg and "geometry.cg_height_m" in msg
    assert info.value.key == "tire.cornering_stiffnes_scale"


def test_unknown_file_key_and_section_list_valid_names(tmp_path: Path) -> None:
    with pytest.raises(ParameterError) as info:
        build_plant_params({"mass": {"total_mass": 1200.0}})
    assert "mass.total_mass_kg" in str(info.value) and "mass.total_mass" in str(info.value)
    path = tmp_path / "bad.toml"
    path.write_text("[chasis]\nbody_spring_n_m = 1.0\n")
    with pytest.raises(ParameterError) as info:
        load_plant_params(path)
    assert "chasis" in str(info.value) and "chassis" in str(info.value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_rejected(value: float, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="finite"):
        load_plant_params(overrides={"mass.total_mass_kg": value})
    path = tmp_path / "nonfinite.toml"
    text = {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan")
    path.write_text(f"[geometry]\ncg_height_m = {text}\n")
    assert not math.isfinite(tomllib.loads(path.read_text())["geometry"]["cg_height_m"])
    with pytest.raises(ParameterError, match="finite"):
        load_plant_params(path)


def test_derived_masses() -> None:
    params = load_plant_params()
    r = 2.54 / math.sqrt(3.0)
    wheel = 945.0 / (3.0 * r * r)
    assert params.wheel_unit_mass_kg == pytest.approx(wheel, rel=1e-12)
    assert params.wheel_unit_mass_kg == pytest.approx(146.5, abs=0.05)
    assert params.central_mass_kg == pytest.approx(1200.0 - 3.0 * wheel, rel=1e-12)
    assert params.central_mass_kg == pytest.approx(760.5, abs=0.1)
    # derived, not stored: it follows the geometry (3 r^2 = edge^2 for the triangle)
    wider = load_plant_params(overrides={"geometry.edge_length_m": 3.0})
    assert wider.wheel_unit_mass_kg == pytest.approx(945.0 / 9.0, rel=1e-12)
    assert wider.central_mass_kg == pytest.approx(1200.0 - 315.0, rel=1e-12)
