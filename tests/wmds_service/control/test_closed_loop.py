"""The closed loop on the paper maneuvers (SPEC §5-§6), plain vs compiled, and the record
precision."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant.layout import X
from plant.params import PlantParams
from wmds_service.control.layout import D
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    load_control_params,
)
from wmds_service.scenarios.paper import build_paper_reference
from wmds_service.simulation import SimulationResult, simulate

REPO = Path(__file__).resolve().parents[3]

# independent geometry and mass (paper Table 2)
IZZ_KG_M2 = 945.0 + 3 * 1.09  # platform + steer units: the moment the allocation produces

# --------------------------------------------------------------------------- paper maneuvers
def _paper_control() -> ControlParams:
    return load_control_params(overrides={"tilt.enabled": 0, "washout.enabled": 0})


@pytest.mark.parametrize("setup", ["kinOLC", "dynOLC", "kinCLC", "dynCLC"])
def test_tjunction_runs_through_standstill(plant: PlantParams, setup: str) -> None:
    ref = build_paper_reference("tjunction", plant.solver.dt_s)
    result = simulate(ref, SETUPS[setup], plant, _paper_control())
    for arr in (result.states, result.outputs, result.inputs, result.diagnostics):
        assert np.all(np.isfinite(arr))
    speed = np.hypot(result.states[:, X.VEL_X], result.states[:, X.VEL_Y])
    stop = np.flatnonzero(ref.speed_m_s[: len(speed)] == 0.0)
    assert stop.size > 1000, "the reference has a stop"
    # the base passes through standstill within 1 s of the reference's stop
    window = speed[stop[0] - 1000:stop[-1] + 1000]
    print(f"T-junction {setup}: min speed around the stop {window.min():.2e} m/s, "
          f"max speed {speed.max():.2f} m/s")
    assert speed.max() < 7.0
    assert window.min() < 0.05


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e * e)))


def _errors(result: SimulationResult) -> tuple[float, float]:
    ref = result.reference
    n = result.n_steps
    _, ay, yaw_acc = result.perceived()
    return _rms(ref.ay_m_s2[:n] - ay), _rms(ref.yaw_acc_rad_s2[:n] - yaw_acc)


@pytest.mark.parametrize("mc", ["dyn", "kin"])
def test_closed_loop_beats_open_loop_on_horizontal8(plant: PlantParams, mc: str) -> None:
    ref = build_paper_reference("horizontal8", plant.solver.dt_s)
    control = _paper_control()
    olc = _errors(simulate(ref, SETUPS[f"{mc}OLC"], plant, control))
    clc = _errors(simulate(ref, SETUPS[f"{mc}CLC"], plant, control))
    print(f"horizontal-8 RMS errors (ay m/s^2, yaw acc rad/s^2): {mc}OLC {olc[0]:.4f} "
          f"{olc[1]:.4f}, {mc}CLC {clc[0]:.4f} {clc[1]:.4f}")
    assert clc[0] < olc[0]
    assert clc[1] < olc[1]


# --------------------------------------------------------------------------- plain vs compiled
_LOOP_SCRIPT = """
import sys
import numpy as np
from plant import _jit
from plant.params import load_plant_params
from wmds_service.control.params import SETUPS, load_control_params
from wmds_service.scenarios.paper import build_paper_reference
from wmds_service.simulation import simulate
plant = load_plant_params()
control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
control_mf = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                           "mc.slip_model": 1})
ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(0.3)
arrays = {}
control_obs = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1,
                                            "mc.state_source": 2})
noisy = load_plant_params(overrides={"sensors.imu_accel_noise_std_m_s2": 0.05,
                                     "sensors.imu_gyro_bias_rad_s": 0.001,
                                     "sensors.encoder_noise_std_rad_s": 0.1})
runs = [(name, setup, control, plant) for name, setup in SETUPS.items()]
runs += [("dynOLC+mf", SETUPS["dynOLC"], control_mf, plant),
         ("dynCLC+mf", SETUPS["dynCLC"], control_mf, plant),
         ("dynCLC+observer", SETUPS["dynCLC"], control_obs, noisy)]
for name, setup, ctl, pl in runs:
    r = simulate(ref, setup, pl, ctl, start_moving=True, record_dtype=np.float64)
    for field in ("states", "outputs", "inputs", "diagnostics"):
        arrays[f"{name}.{field}"] = getattr(r, field)
np.savez(sys.argv[1], **arrays)
print(_jit.JIT_ENABLED)
"""


def _run_loop_script(out: Path, no_jit: bool) -> None:
    env = dict(os.environ)
    env["WMDS_NO_JIT"] = "1" if no_jit else "0"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, "-c", _LOOP_SCRIPT, str(out)], cwd=REPO, env=env,
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == str(not no_jit)  # JIT_ENABLED in the child


def test_plain_and_compiled_loop_agree(tmp_path: Path) -> None:
    """The same runs (4 setups, 2 with the MF slip model, 1 with the observer on noisy
    sensors) in a plain-Python child and a compiled child agree."""
    _run_loop_script(tmp_path / "plain.npz", no_jit=True)
    _run_loop_script(tmp_path / "compiled.npz", no_jit=False)
    plain = np.load(tmp_path / "plain.npz")
    compiled = np.load(tmp_path / "compiled.npz")
    assert set(plain.files) == set(compiled.files) and plain.files
    worst = 0.0
    for key in plain.files:
        mine, other = compiled[key], plain[key]
        if key.endswith(".diagnostics"):
            assert np.abs(mine[:, D.TILT_Y]).max() > 0.0, f"{key}: tilt not exercised"
        assert mine.shape == other.shape and np.all(np.isfinite(mine)), key
        worst = max(worst, float((np.abs(mine - other) / (1.0 + np.abs(other))).max()))
        np.testing.assert_allclose(mine, other, rtol=1e-9, atol=1e-9, err_msg=key)
    print(f"closed loop plain vs compiled (0.3 s horizontal-8, 4 setups, 2 with the MF slip "
          "model, 1 with the observer on noisy sensors): max rel diff "
          f"{worst:.2e}")


def test_record_precision_does_not_change_the_run(plant: PlantParams) -> None:
    """The loop runs in float64 on its own arrays: a float32 record is the float64 record
    rounded, value for value, and the default record is float32."""
    control = load_control_params(overrides={"tilt.enabled": 1, "washout.enabled": 1})
    ref = build_paper_reference("horizontal8", plant.solver.dt_s).truncated(2.0)
    r64 = simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float64)
    r32 = simulate(ref, SETUPS["dynCLC"], plant, control)
    for field in ("states", "outputs", "inputs", "diagnostics"):
        a32, a64 = getattr(r32, field), getattr(r64, field)
        assert a32.dtype == np.float32 and a64.dtype == np.float64, field
        np.testing.assert_array_equal(a32, a64.astype(np.float32), err_msg=field)
    with pytest.raises(ValueError, match="record_dtype"):
        simulate(ref, SETUPS["dynCLC"], plant, control, record_dtype=np.float16)
