"""MF-Tyre 6.1 / 6.2: MFeval reference values, pressure physics, limits, reader errors."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from plant.tire import (
    TireIndex,
    TireParameterError,
    TireParameters,
    TirFormatError,
    cornering_stiffness,
    mf6x_forces,
    mf6x_relaxation_lengths,
    mf6x_rolling_resistance_moment,
    read_tir,
    rolling_resistance_lever_m,
    steady_state_forces,
    tire_forces,
    tire_rolling_resistance_moment,
    with_inflation_pressure,
)

DATA = Path(__file__).resolve().parents[1] / "data"
MF61 = DATA / "MagicFormula61_Parameters.tir"
MF62 = DATA / "MagicFormula62_Parameters.tir"
MF61_220 = DATA / "MagicFormula61_Parameters_220kPa.tir"

#: Worst deviation from MFeval 4.0, relative to max(|value|, 1 N or N m), over every row of
#: each reference file, measured (plain Python and numba alike) on 2026-12-17:
#:
#: ========================== ========= ========= =========
#: file                       Fx        Fy        Mz
#: ========================== ========= ========= =========
#: mf61_reference.csv         4.91e-15  8.33e-12  6.34e-14
#: mf62_reference.csv         4.91e-15  8.33e-12  6.34e-14
#: mf61_220kpa_reference.csv  4.89e-15  1.07e-11  4.12e-14
#: mf61_reference_um121.csv   4.77e-15  8.22e-12  6.08e-14
#: ========================== ========= ========= =========
#:
#: (Fy's worst rows are |Fy| < 2 N at 10.1 kN, where Gyk Fy0 and SVyk nearly cancel: 1.4e-11 N
#: absolute.) The bounds asserted are twice the worst of the four files; the issue asks 1e-9.
BOUNDS = {"Fx": 2 * 4.91e-15, "Fy": 2 * 1.07e-11, "Mz": 2 * 6.34e-14}

REFERENCES = [
    (MF61, "mf61_reference.csv", False, "useMode = 111"),
    (MF62, "mf62_reference.csv", False, "useMode = 111"),
    (MF61_220, "mf61_220kpa_reference.csv", False, "INFLPRES changed from 260000 to 220000"),
    (MF61, "mf61_reference_um121.csv", True, "useMode = 121"),
]


def _read_reference(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    header = [line for line in lines if line.startswith("#")]
    rows = [line for line in lines if line and not line.startswith("#")]
    names = rows[0].split(",")
    data = np.array([[float(v) for v in line.split(",")] for line in rows[1:]])
    return header, names, data


@pytest.fixture(scope="module")
def mf61() -> TireParameters:
    return read_tir(MF61)


@pytest.fixture(scope="module")
def mf61_220() -> TireParameters:
    return read_tir(MF61_220)


def _kya_from_coefficients(tire: TireParameters, fz: float, pressure: float) -> float:
    # (4.E25) at zero camber, written out from the file's coefficients
    fz0p = tire.LFZO * tire.FNOMIN
    dpi = (pressure - tire.NOMPRES) / tire.NOMPRES
    return abs(
        tire.PKY1 * fz0p * (1 + tire.PPY1 * dpi)
        * math.sin(tire.PKY4 * math.atan((fz / fz0p) / (tire.PKY2 * (1 + tire.PPY2 * dpi))))
        * tire.LKY
    )  # fmt: skip


# --------------------------------------------------------------------------- MFeval reference
@pytest.mark.parametrize(("tir", "csv", "alpha_star", "header_says"), REFERENCES)
def test_matches_mfeval_reference_on_every_row(
    tir: Path, csv: str, alpha_star: bool, header_says: str
) -> None:
    header, names, data = _read_reference(DATA / csv)
    assert any(header_says in line for line in header), f"{csv} is not what it claims"
    assert names == ["Fz", "kappa", "alpha", "gamma", "Vx", "Fx", "Fy", "Mz"]
    assert len(data) == 486
    # the grid exercises combined slip and camber
    assert np.any((data[:, 1] != 0) & (data[:, 2] != 0) & (data[:, 3] != 0))
    tire = dataclasses.replace(read_tir(tir), alpha_star=alpha_star)
    outputs = steady_state_forces(tire, *(data[:, i] for i in range(5)))
    summary = []
    for name, mine, ref in zip(("Fx", "Fy", "Mz"), outputs, data[:, 5:].T, strict=True):
        relative = np.abs(mine - ref) / np.maximum(np.abs(ref), 1.0)
        row = int(np.argmax(relative))
        summary.append(f"{name} {relative[row]:.2e} at {data[row, :5].tolist()}")
        assert relative[row] <= BOUNDS[name], f"{csv}: {summary[-1]}"
        assert relative[row] <= 1e-9
    print(f"{csv}: worst deviation from MFeval: " + "; ".join(summary))


def test_mf62_forces_are_those_of_mf61(mf61: TireParameters) -> None:
    mf62 = read_tir(MF62)
    assert mf62.version == "MF-Tyre 6.2 (FITTYP 62)" and mf61.version == "MF-Tyre 6.1 (FITTYP 61)"
    p61, p62 = mf61.as_array(), mf62.as_array()
    differ = np.flatnonzero(p61 != p62)
    assert differ.tolist() == [int(TireIndex.FITTYP)]  # the version field only
    point = (5000.0, 0.05, -0.03, 0.02, 12.0)
    assert tire_forces(p61, *point) == tire_forces(p62, *point) == mf6x_forces(p61, *point)


def test_version_and_unsupported_parts_are_stated(mf61: TireParameters) -> None:
    text = mf61.describe()
    assert "MF-Tyre 6.1 (FITTYP 61)" in text and "INFLPRES 260 kPa" in text
    assert "turn slip" in text and "[TURNSLIP_COEFFICIENTS] ignored" in text
    assert any("MF 6.2 vertical" in note for note in read_tir(MF62).unsupported)
    assert not any("MF 6.2" in note for note in mf61.unsupported)


# --------------------------------------------------------------------------- pressure physics
def test_pressure_changes_cornering_stiffness_as_the_coefficients_say(
    mf61: TireParameters, mf61_220: TireParameters
) -> None:
    fz = mf61.FNOMIN
    expected_260 = _kya_from_coefficients(mf61, fz, 260e3)
    expected_220 = _kya_from_coefficients(mf61, fz, 220e3)
    assert expected_220 / expected_260 == pytest.approx(1.051, abs=1e-3)  # +5 % at -15 % dpi
    assert float(cornering_stiffness(mf61, fz)) == pytest.approx(expected_260, rel=1e-14)
    assert float(cornering_stiffness(mf61_220, fz)) == pytest.approx(expected_220, rel=1e-14)
    # the slope of the evaluated force at alpha = 0 differs from Kya only through the shift SHy;
    # it is the issue's 141.6 kN/rad at 260 kPa and 148.8 kN/rad at 220 kPa
    h = 1e-6
    for tire, expected, issue in ((mf61, expected_260, 141.6e3), (mf61_220, expected_220, 148.8e3)):
        fy_plus, fy_minus = (float(steady_state_forces(tire, fz, 0.0, a, 0.0, 10.0)[1])
                             for a in (h, -h))  # fmt: skip
        slope = -(fy_plus - fy_minus) / (2 * h)
        assert slope == pytest.approx(expected, rel=1e-3)
        assert slope == pytest.approx(issue, abs=50.0)
    # it is PPY1 and PPY2 that do it: without them the pressure leaves Kya alone
    no_ppy = {"PPY1": 0.0, "PPY2": 0.0}
    assert float(cornering_stiffness(dataclasses.replace(mf61_220, **no_ppy), fz)) == float(
        cornering_stiffness(dataclasses.replace(mf61, **no_ppy), fz)
    )


def test_pressure_changes_peak_friction_as_the_coefficients_say(
    mf61: TireParameters, mf61_220: TireParameters
) -> None:
    fz = mf61.FNOMIN  # dfz = 0
    kappa = np.linspace(0.0, 0.5, 50_001)
    alpha = np.linspace(0.0, 0.5, 50_001)
    for tire in (mf61, mf61_220):
        dpi = (tire.INFLPRES - tire.NOMPRES) / tire.NOMPRES
        # Fx0 peak = Dx + SVx, Dx = PDX1 (1 + PPX3 dpi + PPX4 dpi^2) Fz (4.E12, 4.E13)
        peak_x = fz * tire.PDX1 * (1 + tire.PPX3 * dpi + tire.PPX4 * dpi**2) + fz * tire.PVX1
        fx = steady_state_forces(tire, fz, kappa, 0.0, 0.0, 10.0)[0]
        assert fx.max() == pytest.approx(peak_x, rel=1e-6)
        # Fy0 trough = -Dy + SVy, Dy = PDY1 (1 + PPY3 dpi + PPY4 dpi^2) Fz (4.E22, 4.E23)
        peak_y = fz * tire.PDY1 * (1 + tire.PPY3 * dpi + tire.PPY4 * dpi**2)
        fy = steady_state_forces(tire, fz, 0.0, alpha, 0.0, 10.0)[1]
        assert fy.min() == pytest.approx(-peak_y + fz * tire.PVY1, rel=1e-6)


def test_pressure_override_equals_the_file_at_that_pressure(
    mf61: TireParameters, mf61_220: TireParameters
) -> None:
    fz, kappa, alpha = np.meshgrid([2000.0, 6000.0, 11000.0], np.linspace(-0.4, 0.4, 9),
                                   np.linspace(-0.3, 0.3, 7), indexing="ij")  # fmt: skip
    override = steady_state_forces(mf61, fz, kappa, alpha, 0.03, 10.0, pressure=220e3)
    file_220 = steady_state_forces(mf61_220, fz, kappa, alpha, 0.03, 10.0)
    for a, b in zip(override, file_220, strict=True):
        np.testing.assert_array_equal(a, b)
    moved = with_inflation_pressure(mf61, 220e3)
    np.testing.assert_array_equal(moved.as_array(), mf61_220.as_array())
    assert mf61.INFLPRES == 260e3  # unchanged
    # the vertical stiffness follows the pressure: Cz0 (1 + PFZ1 dpi)
    assert moved.vertical_stiffness_n_m == pytest.approx(
        mf61.VERTICAL_STIFFNESS * (1 + mf61.PFZ1 * (220e3 - 260e3) / 260e3), rel=1e-15
    )
    assert mf61.vertical_stiffness_n_m == mf61.VERTICAL_STIFFNESS


def test_pressure_override_is_saturated_to_the_file_range(mf61: TireParameters) -> None:
    point = (6000.0, 0.04, -0.05, 0.02, 10.0)
    low, high = mf61.pressure_range_pa
    assert (low, high) == (200e3, 400e3)
    at = {p: [float(v) for v in steady_state_forces(mf61, *point, pressure=p)]
          for p in (150e3, low, 300e3, high, 600e3)}  # fmt: skip
    assert at[150e3] == at[low] and at[600e3] == at[high]
    assert at[low] != at[300e3] != at[high]
    # the tire's own pressure, however, must lie in the range
    with pytest.raises(TireParameterError, match=r"outside the file's valid range") as error:
        with_inflation_pressure(mf61, 150e3)
    assert error.value.key == "INFLPRES"
    with pytest.raises(ValueError, match="no pressure terms"):
        steady_state_forces(read_tir(DATA / "MagicFormula52_Parameters.tir"), *point, pressure=2e5)


# --------------------------------------------------------------------------- limits of the file
def test_limits_of_the_file_are_applied(mf61: TireParameters) -> None:
    p = mf61.as_array()
    assert (mf61.FZMAX, mf61.KPUMAX, mf61.ALPMAX, mf61.CAMMAX) == (18000.0, 1.0, 0.96, 0.105)
    assert mf6x_forces(p, 25_000.0, 0.1, 0.05, 0.0, 10.0) == mf6x_forces(
        p, mf61.FZMAX, 0.1, 0.05, 0.0, 10.0
    )
    assert mf6x_forces(p, 6000.0, 1.7, 0.05, 0.0, 10.0) == mf6x_forces(
        p, 6000.0, mf61.KPUMAX, 0.05, 0.0, 10.0
    )
    assert mf6x_forces(p, 6000.0, -3.0, 0.05, 0.0, 10.0) == mf6x_forces(
        p, 6000.0, mf61.KPUMIN, 0.05, 0.0, 10.0
    )
    assert mf6x_forces(p, 6000.0, 0.1, -1.3, 0.0, 10.0) == mf6x_forces(
        p, 6000.0, 0.1, mf61.ALPMIN, 0.0, 10.0
    )
    assert mf6x_forces(p, 6000.0, 0.1, 0.05, 0.3, 10.0) == mf6x_forces(
        p, 6000.0, 0.1, 0.05, mf61.CAMMAX, 10.0
    )
    assert mf6x_forces(p, 0.0, 0.1, 0.05, 0.0, 10.0) == (0.0, 0.0, 0.0)
    assert mf6x_forces(p, -50.0, 0.1, 0.05, 0.0, 10.0) == (0.0, 0.0, 0.0)


def test_load_below_fzmin_acts_on_trail_and_residual_moment_only(mf61: TireParameters) -> None:
    # MFeval: below FZMIN the forces use Fz, the peak trail Dt and residual moment Dr use FZMIN.
    # With Dr = 0 and s = 0, Mz = -t Fy' and t is proportional to that load: FZMIN = 2 Fz
    # doubles Mz and leaves Fx, Fy as they are.
    trail_only = dataclasses.replace(mf61, QDZ6=0.0, QDZ7=0.0, QDZ8=0.0, QDZ9=0.0, QDZ10=0.0,
                                     QDZ11=0.0, SSZ1=0.0, SSZ2=0.0, SSZ3=0.0, SSZ4=0.0)  # fmt: skip
    limited = dataclasses.replace(trail_only, FZMIN=2000.0)
    point = (1000.0, 0.03, 0.04, 0.01, 10.0)
    fx0, fy0, mz0 = mf6x_forces(trail_only.as_array(), *point)
    fx1, fy1, mz1 = mf6x_forces(limited.as_array(), *point)
    assert (fx1, fy1) == (fx0, fy0) and mz0 != 0.0
    assert mz1 == pytest.approx(2.0 * mz0, rel=1e-12)
    above = (2500.0, *point[1:])
    assert mf6x_forces(limited.as_array(), *above) == mf6x_forces(trail_only.as_array(), *above)


def test_never_nan_over_extreme_inputs(mf61: TireParameters) -> None:
    grid = np.meshgrid([0.0, 1.0, 100.0, 6752.0, 30_000.0], [-2.0, -0.3, 0.0, 0.3, 2.0],
                       [-1.5, -0.2, 0.0, 0.2, 1.5], [-0.3, 0.0, 0.3],
                       [-5.0, 0.0, 0.3, 1.0, 10.0], [1e5, 2.6e5, 1e6])  # fmt: skip
    for tire in (mf61, dataclasses.replace(mf61, alpha_star=True),
                 dataclasses.replace(mf61, PKY2=0.0, PKY5=0.0, QBZ10=0.0, RHX1=0.0)):  # fmt: skip
        outputs = steady_state_forces(tire, *grid[:5], pressure=grid[5])
        assert all(np.all(np.isfinite(out)) for out in outputs)


# --------------------------------------------------------------------------- other kernels
def test_relaxation_lengths_and_rolling_resistance(
    mf61: TireParameters, mf61_220: TireParameters
) -> None:
    fz0 = mf61.FNOMIN
    for tire in (mf61, mf61_220):
        dpi = (tire.INFLPRES - tire.NOMPRES) / tire.NOMPRES
        # sigma = K / C at Fz = FNOMIN (dfz = 0)
        k_xk = fz0 * tire.PKX1 * (1 + tire.PPX1 * dpi + tire.PPX2 * dpi**2)
        c_x = tire.LONGITUDINAL_STIFFNESS * (1 + tire.PCFX3 * dpi)
        c_y = tire.LATERAL_STIFFNESS * (1 + tire.PCFY3 * dpi)
        sigma_kappa, sigma_alpha = mf6x_relaxation_lengths(tire.as_array(), fz0)
        assert sigma_kappa == pytest.approx(k_xk / c_x, rel=1e-14)
        assert sigma_alpha == pytest.approx(
            _kya_from_coefficients(tire, fz0, tire.INFLPRES) / c_y, rel=1e-14
        )
        assert 0.05 < sigma_kappa < 2.0 and 0.1 < sigma_alpha < 2.0
        # My = -R0 Fz0 (QSY1 + QSY3 |v/V0| + QSY4 (v/V0)^4) (p/p0)^QSY8 at Fz = Fz0 (A48)
        v = 10.0 / tire.LONGVL
        coefficient = tire.QSY1 + tire.QSY3 * v + tire.QSY4 * v**4
        pressure_factor = (tire.INFLPRES / tire.NOMPRES) ** tire.QSY8
        expected = -tire.UNLOADED_RADIUS * fz0 * coefficient * pressure_factor * math.tanh(100.0)
        my = mf6x_rolling_resistance_moment(tire.as_array(), fz0, 0.0, 10.0)
        assert my == pytest.approx(expected, rel=1e-14)
    # the feed-forward lever -My/Fz: equal to the kernel's at slow rolling (speed terms -> 0)
    for tire in (mf61, mf61_220, read_tir(DATA / "MagicFormula52_Parameters.tir")):
        p = tire.as_array()
        for fz in (2000.0, 3924.0, 8000.0):
            slow = tire_rolling_resistance_moment(p, fz, 0.0, 1e-6 * tire.LONGVL)
            slow /= math.tanh(1e-6 * tire.LONGVL / 0.1)
            assert rolling_resistance_lever_m(tire, fz) == pytest.approx(-slow / fz, rel=1e-6)
    # zero load: still a positive relaxation length (numerical floor), no moment
    assert min(mf6x_relaxation_lengths(mf61.as_array(), 0.0)) > 0.0
    assert mf6x_rolling_resistance_moment(mf61.as_array(), 0.0, 0.0, 10.0) == 0.0


# --------------------------------------------------------------------------- reader
def _mf61_text() -> str:
    return MF61.read_bytes().decode().replace("\r\n", "\n")


def _replace_line(text: str, key: str, new_line: str) -> tuple[str, int]:
    lines = text.splitlines()
    for number, line in enumerate(lines, start=1):
        if re.match(rf"\s*{key}\s*=", line):
            lines[number - 1] = new_line
            return "\n".join(lines) + "\n", number
    raise AssertionError(f"{key} not in text")


@pytest.mark.parametrize(
    ("key", "new_line", "message"),
    [
        ("INFLPRES", "INFLPRES = 150000", r"key INFLPRES: inflation pressure 150000.0 Pa is "
                                          r"outside the file's valid range"),
        ("INFLPRES", "INFLPRES = 450000", r"key INFLPRES: inflation pressure"),
        ("PRESMIN", "PRESMIN = 500000", r"key PRESMIN: PRESMIN > PRESMAX"),
        ("NOMPRES", "NOMPRES = 0", r"key NOMPRES: NOMPRES must be positive"),
        ("PPY1", "PPY1 = 0.41x", r"key PPY1: non-numeric value"),
        ("PKY4", "PKY4 = 'two'", r"key PKY4: non-numeric value"),
        ("LATERAL_STIFFNESS", "LATERAL_STIFFNESS = -1", r"key LATERAL_STIFFNESS: .* positive"),
        ("INFLPRES", "INFLPRESS = 250000", r"key INFLPRESS: unknown key in \[OPERATING_CONDI"),
    ],
)
def test_bad_mf6x_values_name_file_line_and_key(
    tmp_path: Path, key: str, new_line: str, message: str
) -> None:
    text, line = _replace_line(_mf61_text(), key, new_line)
    path = tmp_path / "bad.tir"
    path.write_text(text)
    with pytest.raises(TirFormatError, match=rf"{re.escape(str(path))}, line {line}, {message}"):
        read_tir(path)


@pytest.mark.parametrize("key", ["NOMPRES", "INFLPRES", "PKY4", "PKY2", "LONGITUDINAL_STIFFNESS"])
def test_missing_coefficient_the_version_needs(tmp_path: Path, key: str) -> None:
    text, _ = _replace_line(_mf61_text(), key, "$ removed")
    path = tmp_path / "missing.tir"
    path.write_text(text)
    with pytest.raises(TirFormatError, match=rf"key {key}: required key is missing \(MF-Tyre 6.1"):
        read_tir(path)


def test_non_si_pressure_unit_is_rejected(tmp_path: Path) -> None:
    text, line = _replace_line(_mf61_text(), "TIME", "TIME = 'second'\nPRESSURE = 'psi'")
    path = tmp_path / "psi.tir"
    path.write_text(text)
    with pytest.raises(TirFormatError, match=rf"line {line + 1}, key PRESSURE: unit 'psi'"):
        read_tir(path)


def test_mf52_file_keeps_its_pressure_keys_unused(tmp_path: Path) -> None:
    from plant.tire import WMDS_TIRE_FILE

    text = WMDS_TIRE_FILE.read_text() + "[OPERATING_CONDITIONS]\nINFLPRES = 2e5\nNOMPRES = 2.2e5\n"
    path = tmp_path / "mf52_with_pressure.tir"
    path.write_text(text)
    tire = read_tir(path)
    assert tire.FITTYP == 6 and tire.INFLPRES == 0.0
    assert dict(tire.extras)["OPERATING_CONDITIONS.INFLPRES"] == "2e5"
    np.testing.assert_array_equal(tire.as_array(), read_tir(WMDS_TIRE_FILE).as_array())


def test_plant_scalings_act_on_mf6x(mf61: TireParameters) -> None:
    # plant.plant_tire scales LKY (tire.cornering_stiffness_scale) and LMUX, LMUY
    # (tire.friction_scale): both must act on an MF 6.x tire as on MF 5.2
    from plant.tire import with_scaling

    fz = np.array([2000.0, 3922.66, 8000.0])
    soft = with_scaling(mf61, LKY=0.6)
    np.testing.assert_allclose(cornering_stiffness(soft, fz), 0.6 * cornering_stiffness(mf61, fz),
                               rtol=1e-14)  # fmt: skip
    slippery = with_scaling(mf61, LMUX=0.5, LMUY=0.5)
    kappa = np.linspace(0.0, 0.5, 50_001)  # fine: the peak moves to smaller slip
    peak = steady_state_forces(mf61, 4000.0, kappa, 0.0, 0.0, 10.0)[0].max()
    assert steady_state_forces(slippery, 4000.0, kappa, 0.0, 0.0, 10.0)[0].max() == pytest.approx(
        0.5 * peak, rel=1e-6
    )
