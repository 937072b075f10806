"""The plant's tire: tire.file (shipped name or path), tire.inflation_pressure_pa, the dispatch
kernels in the plant, and bad tire files named by file, line and key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from plant.model import free_rolling_slips
from plant.params import ParameterError, load_plant_params
from plant.plant_tire import (
    TIRE_DATA_DIR,
    is_default_tire,
    load_file_tire,
    load_plant_tire,
    shipped_tires,
    tire_path,
)
from plant.tire import (
    WMDS_TIRE_FILE,
    mf6x_forces,
    mf52_forces,
    read_tir,
    steady_state_forces,
)
from plant.tire_transient import contact_forces

DATA = Path(__file__).resolve().parents[1] / "data"
MF61 = "MagicFormula61_Parameters.tir"
MF62 = "MagicFormula62_Parameters.tir"
MF52X = "MagicFormula52_Parameters.tir"


def plant(**overrides: object):  # type: ignore[no-untyped-def]
    return load_plant_params(overrides=overrides)


def test_shipped_tires_are_the_example_files_unchanged_with_licences() -> None:
    assert shipped_tires() == (MF52X, MF61, MF62, "wmds_pac2002.tir")
    for name in (MF52X, MF61, MF62):
        assert (TIRE_DATA_DIR / name).read_bytes() == (DATA / name).read_bytes()
    for lic in ("LICENSE-MagicFormula52_Parameters", "LICENSE-MagicFormula6x_Parameters"):
        assert (TIRE_DATA_DIR / lic).read_bytes() == (DATA / lic).read_bytes()


@pytest.mark.parametrize(("name", "fittyp"), [(MF52X, 6), (MF61, 61), (MF62, 62),
                                              ("wmds_pac2002.tir", 6)])
def test_tire_file_selects_the_version(name: str, fittyp: int) -> None:
    tire = load_plant_tire(plant(**{"tire.file": name}))
    assert tire.FITTYP == fittyp
    assert is_default_tire(plant(**{"tire.file": name})) == (name == "wmds_pac2002.tir")


def test_a_path_is_read_from_disk_and_a_name_with_a_separator_is_not_a_shipped_file(
        tmp_path: Path) -> None:
    copy = tmp_path / MF61
    copy.write_bytes((DATA / MF61).read_bytes())
    assert tire_path(str(copy)) == copy
    assert load_plant_tire(plant(**{"tire.file": str(copy)})).FITTYP == 61
    with pytest.raises(ParameterError) as err:
        tire_path(f"sub/{MF61}")  # not looked up in plant/tire/data
    assert err.value.key == "tire.file" and MF61 in err.value.choices
    with pytest.raises(ParameterError) as err:
        tire_path("")
    assert err.value.key == "tire.file"


def test_pressure_override_equals_the_file_written_at_that_pressure() -> None:
    """MF 6.1 at 220 kPa through tire.inflation_pressure_pa = the 220 kPa file of MFeval's
    reference data: every coefficient and the forces."""
    tire = load_plant_tire(plant(**{"tire.file": MF61, "tire.inflation_pressure_pa": 220000.0}))
    ref = read_tir(DATA / "MagicFormula61_Parameters_220kPa.tir")
    np.testing.assert_array_equal(tire.as_array(), ref.as_array())
    fz, kappa, alpha = np.meshgrid([2000.0, 3923.0, 8000.0], [-0.1, 0.0, 0.05],
                                   [-0.2, 0.0, 0.1])
    a = steady_state_forces(tire, fz, kappa, alpha, 0.0, 10.0)
    b = steady_state_forces(ref, fz, kappa, alpha, 0.0, 10.0)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_zero_pressure_keeps_the_file_and_the_mf52_tire_is_unchanged() -> None:
    assert load_plant_tire(plant(**{"tire.file": MF61})).INFLPRES == 260000.0
    default = load_plant_tire(plant())
    np.testing.assert_array_equal(default.as_array(), read_tir(WMDS_TIRE_FILE).as_array())


def test_scalings_still_apply_to_an_mf6x_tire() -> None:
    base = load_file_tire(plant(**{"tire.file": MF62, "tire.cornering_stiffness_scale": 0.6,
                                   "tire.friction_scale": 0.8}))
    scaled = load_plant_tire(plant(**{"tire.file": MF62, "tire.cornering_stiffness_scale": 0.6,
                                      "tire.friction_scale": 0.8}))
    assert scaled.LKY == pytest.approx(0.6 * base.LKY, rel=1e-15)
    assert scaled.LMUY == pytest.approx(0.8 * base.LMUY, rel=1e-15)
    assert base.LKY == read_tir(TIRE_DATA_DIR / MF62).LKY


@pytest.mark.parametrize("pressure", [199999.0, 400001.0, 1e6])
def test_pressure_outside_the_file_limits_names_file_lines_and_keys(pressure: float) -> None:
    with pytest.raises(ParameterError) as err:
        load_plant_tire(plant(**{"tire.file": MF61, "tire.inflation_pressure_pa": pressure}))
    text = str(err.value)
    assert err.value.key == "tire.inflation_pressure_pa"
    assert MF61 in text and "[200000, 400000] Pa" in text
    # PRESMIN / PRESMAX are on lines 105 / 106 of the MFeval file
    assert "line 105, key PRESMIN" in text and "line 106, key PRESMAX" in text


def test_pressure_for_an_mf52_tire_is_refused() -> None:
    with pytest.raises(ParameterError) as err:
        load_plant_tire(plant(**{"tire.inflation_pressure_pa": 250000.0}))
    assert err.value.key == "tire.inflation_pressure_pa"
    assert "wmds_pac2002.tir" in str(err.value) and "no pressure terms" in str(err.value)


def test_negative_pressure_is_refused_by_the_parameter_set() -> None:
    with pytest.raises(ParameterError) as err:
        plant(**{"tire.inflation_pressure_pa": -1.0})
    assert err.value.key == "tire.inflation_pressure_pa"


def _edited(tmp_path: Path, old: bytes, new: bytes, name: str = "bad.tir") -> str:
    text = (DATA / MF61).read_bytes()
    assert old in text
    path = tmp_path / name
    path.write_bytes(text.replace(old, new, 1))
    return str(path)


def _line(path: str, key: bytes) -> int:
    for i, line in enumerate(Path(path).read_bytes().splitlines(), start=1):
        if line.split(b"=")[0].strip() == key:
            return i
    raise AssertionError(key)


@pytest.mark.parametrize(("key", "old", "new", "message"), [
    ("FITTYP", b"= 61 ", b"= 99 ", "unsupported FITTYP 99"),
    ("PKY1", b"PKY1                      \t = 27.42326", b"PKY1                      \t = abc",
     "non-numeric"),
    ("LENGTH", b"'meter'", b"'inch'", "SI units only"),
    # INFLPRES (260 kPa) outside a PRESMAX cut to 250 kPa: the pressure is named
    ("INFLPRES", b"PRESMAX                   \t = 400000",
     b"PRESMAX                   \t = 250000", "outside the file's valid range"),
])
def test_a_bad_file_is_a_parameter_error_naming_file_line_and_key(
        tmp_path: Path, key: str, old: bytes, new: bytes, message: str) -> None:
    path = _edited(tmp_path, old, new)
    with pytest.raises(ParameterError) as err:
        load_plant_tire(plant(**{"tire.file": path}))
    text = str(err.value)
    assert err.value.key == "tire.file"
    assert path in text and f"key {key}" in text and message in text
    assert f"line {_line(path, key.encode())}" in text


def test_a_missing_required_coefficient_is_named(tmp_path: Path) -> None:
    text = (DATA / MF61).read_bytes()
    lines = [ln for ln in text.split(b"\n") if not ln.startswith(b"PCY1 ")]
    assert len(lines) < len(text.split(b"\n"))
    path = tmp_path / "nopcy1.tir"
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(ParameterError) as err:
        load_plant_tire(plant(**{"tire.file": str(path)}))
    assert "key PCY1" in str(err.value) and str(path) in str(err.value)


def test_plant_contact_forces_dispatch_on_the_version() -> None:
    """The plant's contact forces are the file's MF version (fade 0: no low-speed terms)."""
    from plant.model import build_plant_vector

    for name, kernel in ((MF61, mf6x_forces), ("wmds_pac2002.tir", mf52_forces)):
        params = plant(**{"tire.file": name})
        tp = load_plant_tire(params).as_array()
        p = build_plant_vector(params)
        for fz, kappa, alpha, vx in ((3900.0, 0.02, -0.05, 8.0), (6000.0, -0.1, 0.2, 3.0)):
            fx, fy, mz, _ = contact_forces(p, tp, fz, kappa, alpha, vx, -kappa * vx, 0.0, 0.0)
            assert (fx, fy, mz) == kernel(tp, fz, kappa, alpha, 0.0, vx)


def test_free_rolling_slips_zero_the_forces_of_an_mf6x_tire() -> None:
    params = plant(**{"tire.file": MF62})
    tp = load_plant_tire(params).as_array()
    kappa, alpha = free_rolling_slips(tp, params.static_wheel_load_n, 5.0)
    fx, fy, _ = mf6x_forces(tp, params.static_wheel_load_n, kappa, alpha, 0.0, 5.0)
    assert abs(fx) < 1e-6 and abs(fy) < 1e-6
    assert math.isfinite(kappa) and math.isfinite(alpha)
