"""Any tire in every interface: the MC's c_alpha and rolling-resistance feed-forward follow the
tire file, jobs name shipped tires only (paths on the command line), sweeps take string grids,
suites take tire.file, and every bad tire is exit 2 naming file, line and key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from plant.params import load_plant_params
from plant.plant_tire import load_file_tire, load_plant_tire
from plant.tire import read_tir
from wmds_service.cli.registry import main
from wmds_service.control.layout import C
from wmds_service.control.params import (
    build_control_vector,
    get_setup,
    load_control_params,
    mc_cornering_stiffness_n_rad,
)
from wmds_service.errors import InputError
from wmds_service.runner import prepare_job, run_job, validate_job
from wmds_service.studies.sweep import expand_grid

DATA = Path(__file__).resolve().parents[1] / "data"
MF61 = "MagicFormula61_Parameters.tir"


def _kya_mf61(tire, fz: float) -> float:  # type: ignore[no-untyped-def]
    """|Kya| at zero camber written out from Pacejka (2012) eq. (4.E25) with the MF 6.1
    pressure terms (PPY1, PPY2), independent of plant.tire."""
    fz0 = tire.FNOMIN * tire.LFZO
    dpi = (tire.INFLPRES - tire.NOMPRES) / tire.NOMPRES
    return abs(tire.PKY1 * fz0 * (1 + tire.PPY1 * dpi) * math.sin(
        tire.PKY4 * math.atan(fz / (tire.PKY2 * (1 + tire.PPY2 * dpi) * fz0))) * tire.LKY)


def _control_vector(overrides: dict) -> np.ndarray:
    job = prepare_job("horizontal8", "dynCLC", 0.1, overrides)
    return build_control_vector(job.control, job.plant, get_setup("dynCLC"), full_scale=True)


def test_default_tire_keeps_the_paper_c_alpha_and_the_rr_lever() -> None:
    c = _control_vector({})
    assert c[C.C_ALPHA] == 67000.0
    tire = read_tir(Path(__file__).resolve().parents[2] / "plant/tire/data/wmds_pac2002.tir")
    assert c[C.RR_COEF] == tire.UNLOADED_RADIUS * tire.QSY1
    c = _control_vector({"tire.cornering_stiffness_scale": 0.6})
    assert c[C.C_ALPHA] == 67000.0 * 0.6


@pytest.mark.parametrize("pressure", [0.0, 220000.0, 380000.0])
def test_c_alpha_of_another_tire_is_its_kya_at_the_static_load(pressure: float) -> None:
    over = {"tire.file": MF61, "tire.inflation_pressure_pa": pressure}
    plant = load_plant_params(overrides=over)
    tire = load_file_tire(plant)
    expected = _kya_mf61(tire, plant.static_wheel_load_n)
    assert mc_cornering_stiffness_n_rad(load_control_params(), plant) == pytest.approx(
        expected, rel=1e-13)
    c = _control_vector({**over, "tire.cornering_stiffness_scale": 0.5})
    # the plant's LKY scale and the MC's c_alpha move together; c_alpha is of the file tire
    assert c[C.C_ALPHA] == pytest.approx(0.5 * expected, rel=1e-13)


def test_lower_pressure_raises_the_mf61_c_alpha_as_ppy1_ppy2_say() -> None:
    """PPY1 > 0, PPY2 > 0 and dpi < 0 at 220 kPa: the peak factor falls and the load curve
    steepens; at the WMDS static load the second wins (Kya 91.1 -> 99.9 kN/rad)."""
    plant = load_plant_params()
    ca = [mc_cornering_stiffness_n_rad(load_control_params(), load_plant_params(overrides={
        "tire.file": MF61, "tire.inflation_pressure_pa": p})) for p in (220000.0, 260000.0)]
    assert ca[0] > ca[1] * 1.05
    assert ca[1] == pytest.approx(_kya_mf61(read_tir(DATA / MF61), plant.static_wheel_load_n),
                                  rel=1e-13)


def test_rr_lever_of_an_mf6x_tire_follows_a48_at_the_static_load() -> None:
    over = {"tire.file": MF61, "tire.inflation_pressure_pa": 220000.0}
    plant = load_plant_params(overrides=over)
    t = load_plant_tire(plant)
    fz = plant.static_wheel_load_n
    lever = (t.UNLOADED_RADIUS * t.QSY1 * t.LMY * (t.FNOMIN / fz) * (fz / t.FNOMIN) ** t.QSY7
             * (220000.0 / t.NOMPRES) ** t.QSY8)
    assert _control_vector(over)[C.RR_COEF] == pytest.approx(lever, rel=1e-14)


def test_jobs_name_shipped_tires_and_paths_only_from_the_command_line(tmp_path: Path) -> None:
    copy = tmp_path / "mine.tir"
    copy.write_bytes((DATA / MF61).read_bytes())
    validate_job("horizontal8", "dynCLC", 1.0, {"tire.file": MF61})
    with pytest.raises(InputError) as err:
        validate_job("horizontal8", "dynCLC", 1.0, {"tire.file": str(copy)})
    assert err.value.field == "params.tire.file" and MF61 in err.value.choices
    assert "never a path" in err.value.message
    with pytest.raises(InputError):  # a shipped file named by its path is a path too
        validate_job("horizontal8", "dynCLC", 1.0,
                     {"tire.file": str(Path("plant/tire/data") / MF61)})
    validate_job("horizontal8", "dynCLC", 1.0, {"tire.file": str(copy)}, allow_tire_paths=True)


def test_a_number_for_tire_file_and_a_string_for_a_number_are_refused() -> None:
    with pytest.raises(InputError) as err:
        validate_job("horizontal8", "dynCLC", 1.0, {"tire.file": 3.0})
    assert err.value.field == "params.tire.file"
    with pytest.raises(InputError) as err:
        validate_job("horizontal8", "dynCLC", 1.0, {"tire.friction_scale": "soft"})
    assert err.value.field == "params.tire.friction_scale"


@pytest.mark.parametrize("name", [MF61, "MagicFormula62_Parameters.tir",
                                  "MagicFormula52_Parameters.tir"])
def test_car_tires_far_from_the_wmds_load_run_finite(name: str) -> None:
    job = prepare_job("horizontal8", "dynCLC", 3.0, {"tire.file": name})
    result, metrics = run_job(job)
    assert metrics["finite"] and np.isfinite(result.states).all()
    assert metrics["errors"]["ay"]["rms"] < 1.0  # it tracks: the MC knows the tire
    # the run used this tire: its radius sets the static wheel speed
    assert job.plant.tire.file == name


def test_a_truck_tire_file_from_disk_runs_finite() -> None:
    """Project Chrono's PAC2002 truck tire: FNOMIN 35 kN, nine times the WMDS wheel load."""
    job = prepare_job("tjunction", "dynCLC", 2.0,
                      {"tire.file": str(DATA / "Generic_Pac02Tire.tir")}, allow_tire_paths=True)
    result, metrics = run_job(job)
    assert metrics["finite"] and np.isfinite(result.outputs).all()


def test_cli_run_with_a_bad_tire_exits_2_naming_file_line_key(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tir"
    bad.write_bytes((DATA / MF61).read_bytes().replace(b"= 61 ", b"= 77 ", 1))
    out = tmp_path / "out"
    assert main(["run", "--scenario", "horizontal8", "--duration", "0.2", "--set",
                 f"tire.file={bad}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}, line 14, key FITTYP" in err and "unsupported FITTYP 77" in err
    assert not out.exists()
    assert main(["run", "--scenario", "horizontal8", "--duration", "0.2", "--set",
                 f"tire.file={MF61}", "--set", "tire.inflation_pressure_pa=100000",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "tire.inflation_pressure_pa" in err and "PRESMIN" in err


def test_cli_run_with_a_tire_path(tmp_path: Path) -> None:
    copy = tmp_path / "mine.tir"
    copy.write_bytes((DATA / MF61).read_bytes())
    out = tmp_path / "out"
    assert main(["run", "--scenario", "horizontal8", "--duration", "0.3", "--no-mcap", "--set",
                 f"tire.file={copy}", "--set", "tire.inflation_pressure_pa=230000",
                 "--out", str(out)]) == 0
    assert (out / "metrics.json").is_file()


def test_sweep_grid_of_tire_files_names_run_folders_by_file(tmp_path: Path) -> None:
    jobs = expand_grid(["horizontal8"], ["dynCLC"],
                       {"tire.file": [MF61, str(tmp_path / "x" / "b.tir")]},
                       out_root=tmp_path, allow_tire_paths=True)
    assert [j.params["tire.file"] for j in jobs] == [MF61, str(tmp_path / "x" / "b.tir")]
    assert [Path(str(j.out_dir)).name for j in jobs] == [f"file={MF61}", "file=b.tir"]
    assert all(j.allow_tire_paths for j in jobs)
    assert Path(str(jobs[1].out_dir)).parent == tmp_path / "runs" / "horizontal8__dynCLC"


def test_cli_sweep_over_two_tires(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["sweep", "--scenario", "horizontal8", "--setup", "dynCLC", "--duration", "0.3",
                 "--workers", "1", "--set", f"tire.file=wmds_pac2002.tir,{MF61}",
                 "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "summary.json").read_text())
    assert [r["param.tire.file"] for r in rows] == ["wmds_pac2002.tir", MF61]
    assert all(r["error"] == "" for r in rows)
    # a bad tire in the grid is refused before any worker starts
    assert main(["sweep", "--scenario", "horizontal8", "--set", "tire.file=nope.tir",
                 "--out", str(tmp_path / "b")]) == 2
    assert not (tmp_path / "b").exists()
    capsys.readouterr()
