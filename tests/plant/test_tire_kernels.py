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
    mf52_cornering_stiffness,
    mf52_forces,
    read_tir,
    relaxation_lengths,
    rolling_resistance_moment,
)

REPO = Path(__file__).resolve().parents[2]
SHARED_MF52 = REPO / ".." / "shared" / "tires" / "MagicFormula52_Parameters.tir"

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
from plant.tire import (read_tir, mf52_forces, relaxation_lengths, rolling_resistance_moment,
                        mf52_cornering_stiffness)
from plant import _jit
out = {"jit": _jit.JIT_ENABLED, "values": []}
for path, vxlow in json.loads(sys.argv[1]):
    import dataclasses
    p = dataclasses.replace(read_tir(path), VXLOW=vxlow).as_array()
    for fz, kappa, alpha, gamma, vx in json.loads(sys.argv[2]):
        fx, fy, mz = mf52_forces(p, fz, kappa, alpha, gamma, vx)
        out["values"].append([fx, fy, mz, *relaxation_lengths(p, fz),
                              rolling_resistance_moment(p, fz, fx, vx),
                              mf52_cornering_stiffness(p, fz)])
print(json.dumps(out))
"""


def _files() -> list[tuple[str, float]]:
    # the WMDS tire without and with the MFeval low-speed reduction, and the MFeval example
    files = [(str(WMDS_TIRE_FILE), 0.0), (str(WMDS_TIRE_FILE), 1.0)]
    if SHARED_MF52.is_file():
        files.append((str(SHARED_MF52), 1.0))
    return files


def _in_process(files: list[tuple[str, float]]) -> list[list[float]]:
    import dataclasses

    values = []
    for path, vxlow in files:
        p = dataclasses.replace(read_tir(path), VXLOW=vxlow).as_array()
        for fz, kappa, alpha, gamma, vx in POINTS:
            fx, fy, mz = mf52_forces(p, fz, kappa, alpha, gamma, vx)
            values.append(
                [fx, fy, mz, *relaxation_lengths(p, fz), rolling_resistance_moment(p, fz, fx, vx),
                 mf52_cornering_stiffness(p, fz)]
            )  # fmt: skip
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

    for function in (mf52_forces, relaxation_lengths, rolling_resistance_moment):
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
