"""Tire kernels: the plain-Python and numba-compiled paths agree, and compose in numba."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant import _jit
from plant.tire import (
    WMDS_TIRE_FILE,
    mf6x_cornering_stiffness,
    mf6x_forces,
    mf6x_relaxation_lengths,
    mf6x_rolling_resistance_moment,
    mf52_cornering_stiffness,
    mf52_forces,
    read_tir,
    relaxation_lengths,
    rolling_resistance_moment,
    tire_cornering_stiffness,
    tire_forces,
    tire_relaxation_lengths,
    tire_rolling_resistance_moment,
)

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
MF52_FILE = DATA / "MagicFormula52_Parameters.tir"
MF6X_FILES = [DATA / "MagicFormula61_Parameters.tir", DATA / "MagicFormula61_Parameters_220kPa.tir"]

# operating points (fz, kappa, alpha, gamma, vx): pure, combined, camber, limits, low speed
POINTS = [
    (4000.0, 0.0, 0.0, 0.0, 10.0),
    (4000.0, 0.08, -0.04, 0.0, 10.0),
    (2500.0, -0.3, 0.2, 0.05, 3.0),
    (7000.0, 0.02, 0.01, -0.03, 15.0),
    (50.0, 2.0, -1.7, 0.4, 10.0),
    (4000.0, 0.05, 0.03, 0.0, 0.0),
    (4000.0, 0.05, 0.03, 0.02, -4.0),
    (4000.0, -0.1, 0.1, 0.0, 0.4),
    (0.0, 0.1, 0.1, 0.0, 10.0),
]

_SCRIPT = """
import json, sys
from plant.tire import (read_tir, tire_forces, tire_relaxation_lengths,
                        tire_rolling_resistance_moment, tire_cornering_stiffness)
from plant import _jit
out = {"jit": _jit.JIT_ENABLED, "values": []}
for path, vxlow, alpha_star in json.loads(sys.argv[1]):
    import dataclasses
    p = dataclasses.replace(read_tir(path), VXLOW=vxlow, alpha_star=alpha_star).as_array()
    for fz, kappa, alpha, gamma, vx in json.loads(sys.argv[2]):
        fx, fy, mz = tire_forces(p, fz, kappa, alpha, gamma, vx)
        out["values"].append([fx, fy, mz, *tire_relaxation_lengths(p, fz),
                              tire_rolling_resistance_moment(p, fz, fx, vx),
                              tire_cornering_stiffness(p, fz)])
print(json.dumps(out))
"""


def _files() -> list[tuple[str, float, bool]]:
    # the WMDS tire without and with the MFeval low-speed reduction, the MFeval MF 5.2 example,
    # and the MF 6.1 example at 260 and 220 kPa, with alpha-star off and on
    files = [(str(WMDS_TIRE_FILE), 0.0, False), (str(WMDS_TIRE_FILE), 1.0, False),
             (str(MF52_FILE), 1.0, False)]  # fmt: skip
    files += [(str(path), 1.0, False) for path in MF6X_FILES]
    files += [(str(MF6X_FILES[0]), 0.0, True)]
    return files


def _in_process(files: list[tuple[str, float, bool]]) -> list[list[float]]:
    import dataclasses

    values = []
    for path, vxlow, alpha_star in files:
        tire = dataclasses.replace(read_tir(path), VXLOW=vxlow, alpha_star=alpha_star)
        p = tire.as_array()
        if tire.is_mf6x:
            forces, lengths = mf6x_forces, mf6x_relaxation_lengths
            resistance, stiffness = mf6x_rolling_resistance_moment, mf6x_cornering_stiffness
        else:
            forces, lengths = mf52_forces, relaxation_lengths
            resistance, stiffness = rolling_resistance_moment, mf52_cornering_stiffness
        for fz, kappa, alpha, gamma, vx in POINTS:
            fx, fy, mz = forces(p, fz, kappa, alpha, gamma, vx)
            row = [fx, fy, mz, *lengths(p, fz), resistance(p, fz, fx, vx), stiffness(p, fz)]
            # the dispatchers run exactly the version's kernels
            dispatched = [*tire_forces(p, fz, kappa, alpha, gamma, vx), *tire_relaxation_lengths(
                p, fz), tire_rolling_resistance_moment(p, fz, fx, vx), tire_cornering_stiffness(
                p, fz)]  # fmt: skip
            assert dispatched == row
            values.append(row)
    return values


def test_plain_and_compiled_paths_agree() -> None:
    files = _files()
    env = dict(os.environ)
    # run the other path in a subprocess: plain if this process is compiled, and vice versa
    env["WMDS_NO_JIT"] = "0" if not _jit.JIT_ENABLED else "1"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    result = subprocess.run(
        [sys.executable, "-c", _SCRIPT, json.dumps(files), json.dumps(POINTS)],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    other = json.loads(result.stdout.splitlines()[-1])
    assert other["jit"] is (not _jit.JIT_ENABLED)
    mine = np.array(_in_process(files))
    theirs = np.array(other["values"])
    assert mine.shape == theirs.shape
    assert np.all(np.isfinite(mine))
    np.testing.assert_allclose(mine, theirs, rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="WMDS_NO_JIT=1: numba compilation is off")
def test_kernels_are_compiled_and_callable_from_other_kernels() -> None:
    import numba

    for function in (mf52_forces, relaxation_lengths, rolling_resistance_moment, mf6x_forces,
                     tire_forces, tire_relaxation_lengths, tire_rolling_resistance_moment):
        assert isinstance(function, numba.core.registry.CPUDispatcher)

    @numba.njit(cache=False)
    def wheel_step(p: np.ndarray, fz: float, kappa: float, alpha: float, vx: float) -> float:
        fx, fy, mz = mf52_forces(p, fz, kappa, alpha, 0.0, vx)
        sigma_kappa, sigma_alpha = relaxation_lengths(p, fz)
        return fx + fy + mz + sigma_kappa + sigma_alpha + rolling_resistance_moment(p, fz, fx, vx)

    p = read_tir(WMDS_TIRE_FILE).as_array()
    fx, fy, mz = mf52_forces(p, 4000.0, 0.05, 0.02, 0.0, 10.0)
    expected = fx + fy + mz + sum(relaxation_lengths(p, 4000.0))
    expected += rolling_resistance_moment(p, 4000.0, fx, 10.0)
    assert wheel_step(p, 4000.0, 0.05, 0.02, 10.0) == pytest.approx(expected, rel=1e-14)

    @numba.njit(cache=False)
    def any_tire_step(p: np.ndarray, fz: float, kappa: float, alpha: float, vx: float) -> float:
        fx, fy, mz = tire_forces(p, fz, kappa, alpha, 0.0, vx)
        sigma_kappa, sigma_alpha = tire_relaxation_lengths(p, fz)
        return fx + fy + mz + sigma_kappa + sigma_alpha + tire_rolling_resistance_moment(
            p, fz, fx, vx)  # fmt: skip

    # one compiled caller, either version, chosen by the vector's version field
    assert any_tire_step(p, 4000.0, 0.05, 0.02, 10.0) == pytest.approx(expected, rel=1e-14)
    p6 = read_tir(MF6X_FILES[0]).as_array()
    fx, fy, mz = mf6x_forces(p6, 4000.0, 0.05, 0.02, 0.0, 10.0)
    expected = fx + fy + mz + sum(mf6x_relaxation_lengths(p6, 4000.0))
    expected += mf6x_rolling_resistance_moment(p6, 4000.0, fx, 10.0)
    assert any_tire_step(p6, 4000.0, 0.05, 0.02, 10.0) == pytest.approx(expected, rel=1e-14)
