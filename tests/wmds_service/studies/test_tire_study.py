"""wmds tire-study: jobs per (tire, case), the "stops working" rule, the ranking, and an end to
end study of two tires on a one-case suite."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from wmds_service.cli.registry import COMMANDS, main
from wmds_service.errors import InputError
from wmds_service.studies.tire_study import (
    WORKS_FRACTION,
    StudyTire,
    detection_floor_m_s2,
    evaluate_run,
    rank_tires,
    study_jobs,
    study_tires,
)

DATA = Path(__file__).resolve().parents[2] / "data"
MF61 = "MagicFormula61_Parameters.tir"


def _row(ax_rms: float, ay_rms: float, ay_ref: list[float], *, finite: bool = True,
         score: float = 1.0) -> dict:
    err = {"ax": {"rms": ax_rms}, "ay": {"rms": ay_rms}, "yaw_acc": {"rms": 0.1}}
    return {"metrics": {"finite": finite, "errors": err, "perception": {"score": score},
                        "actuators": {"friction_utilization_max": 0.5,
                                      "friction_utilization_p95": 0.3, "energy_j": 1000.0}},
            "signals": {"ax_ref": [0.0] * len(ay_ref), "ay_ref": ay_ref}}


def test_works_is_a_quarter_of_the_reference_rms() -> None:
    ref = [4.0, -4.0, 4.0, -4.0]  # RMS 4 m/s^2: the limit is 1 m/s^2
    assert WORKS_FRACTION == 0.25
    ok = evaluate_run(_row(0.0, 0.999, ref), 0.063)
    bad = evaluate_run(_row(0.0, 1.001, ref), 0.063)
    assert ok["works"] and not bad["works"]
    assert "> 0.25 x RMS reference 4" in bad["failure"]
    # both axes count: 0.8 and 0.8 m/s^2 give 1.13 m/s^2 > 1 m/s^2
    assert not evaluate_run(_row(0.8, 0.8, ref), 0.063)["works"]
    assert evaluate_run(_row(0.0, 0.999, ref), 0.063)["score_m_s2"] == pytest.approx(1.099)


def test_errors_below_the_detection_threshold_work_on_a_still_reference() -> None:
    floor = detection_floor_m_s2()
    assert floor == 0.063  # Benson et al. 1986, X axis
    assert evaluate_run(_row(0.0, 0.05, [0.0, 0.0]), floor)["works"]
    assert not evaluate_run(_row(0.0, 0.07, [0.0, 0.0]), floor)["works"]


def test_non_finite_or_failed_runs_stop_working() -> None:
    rec = evaluate_run(_row(0.1, 0.1, [4.0], finite=False), 0.063)
    assert not rec["works"] and "non-finite" in rec["failure"]
    rec = evaluate_run(_row(0.1, math.nan, [4.0]), 0.063)
    assert not rec["works"] and "non-finite" in rec["failure"]
    rec = evaluate_run({"error": "ValueError: boom"}, 0.063)
    assert rec == {"finite": False, "works": False, "failure": "ValueError: boom"}


def test_ranking_counts_failures_first_then_perception_then_score() -> None:
    tires = [StudyTire(label=x, file=f"{x}.tir") for x in ("a", "b", "c")]

    def rec(tire: str, works: bool, perception: float, score: float) -> dict:
        return {"tire": tire, "case": "k", "works": works, "finite": True,
                "perception_score": perception, "score_m_s2": score, "ay_rms_m_s2": 0.1,
                "friction_utilization_max": 0.4, "energy_j": 10.0}

    records = [rec("a", False, 1.0, 1.0), rec("b", True, 5.0, 2.0), rec("c", True, 5.0, 1.0)]
    ranking = rank_tires(records, tires)
    assert [(s["tire"], s["rank"]) for s in ranking] == [("c", 1), ("b", 2), ("a", 3)]
    assert ranking[2]["stops_working"] == 1 and ranking[2]["stops_working_cases"] == ["k"]


def test_tires_default_to_the_shipped_ones_and_labels_are_unique(tmp_path: Path) -> None:
    assert [t.file for t in study_tires([])] == [
        "MagicFormula52_Parameters.tir", MF61, "MagicFormula62_Parameters.tir",
        "wmds_pac2002.tir"]
    other = tmp_path / MF61
    tires = study_tires([MF61, str(other)])
    assert [t.label for t in tires] == ["MagicFormula61_Parameters",
                                        "MagicFormula61_Parameters#2"]
    with pytest.raises(InputError):
        study_tires([MF61, MF61])


def test_one_job_per_tire_and_case_with_the_case_params_kept() -> None:
    case = SimpleNamespace(scenario="horizontal8", setup="dynCLC", duration_s=30.0,
                           params={"tire.cornering_stiffness_scale": 0.6}, name="h/dynCLC")
    traj = SimpleNamespace(scenario=None, setup="dynCLC", duration_s=None, params={},
                           name="file")
    suite = SimpleNamespace(cases=(case, traj))
    tires = study_tires(["wmds_pac2002.tir", MF61])
    jobs = study_jobs(suite, tires, duration_s=10.0)
    assert [(j.scenario, j.params["tire.file"], j.duration_s) for j in jobs] == [
        ("horizontal8", "wmds_pac2002.tir", 10.0), ("horizontal8", MF61, 10.0)]
    assert all(j.params["tire.cornering_stiffness_scale"] == 0.6 for j in jobs)
    assert all(j.allow_tire_paths and j.keep_signals > 0 for j in jobs)
    assert study_jobs(suite, tires, duration_s=60.0)[0].duration_s == 30.0
    fixed = study_jobs(suite, tires, fixed={"solver.dt_s": 0.0005,
                                            "tire.cornering_stiffness_scale": 2.0})
    assert all(j.params["solver.dt_s"] == 0.0005 for j in fixed)
    assert all(j.params["tire.cornering_stiffness_scale"] == 0.6 for j in fixed)  # case wins


def test_tire_study_is_registered() -> None:
    assert "tire-study" in [c.name for c in COMMANDS]


def test_a_bad_tire_exits_2_before_anything_runs(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tir"
    bad.write_bytes((DATA / MF61).read_bytes().replace(b"'meter'", b"'inch'", 1))
    out = tmp_path / "out"
    assert main(["tire-study", "--tire", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "key LENGTH" in err and "line " in err
    assert main(["tire-study", "--suite", "nosuch", "--out", str(out)]) == 2
    assert "--suite" in capsys.readouterr().err
    assert main(["tire-study", "--set", "tire.file=x.tir", "--out", str(out)]) == 2
    assert "--set" in capsys.readouterr().err
    assert main(["tire-study", "--set", "solver.dt_s=1", "--duration", "1",
                 "--out", str(out)]) == 2
    assert "solver.dt_s" in capsys.readouterr().err
    assert not out.exists()


def test_study_of_two_tires_on_one_case(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    suite = tmp_path / "one.toml"
    suite.write_text('[suite]\nname = "one"\n\n[[case]]\nscenario = "horizontal8"\n'
                     'setup = "dynCLC"\nduration_s = 4.0\n')
    out = tmp_path / "out"
    assert main(["tire-study", "--suite", str(suite), "--tire", "wmds_pac2002.tir",
                 "--tire", str(DATA / MF61), "--workers", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "tire_study.json").read_text())
    assert [r["tire"] for r in doc["runs"]] == ["wmds_pac2002", "MagicFormula61_Parameters"]
    assert doc["tires"]["wmds_pac2002"]["mc_c_alpha_n_rad"] == 67000.0
    assert doc["tires"]["MagicFormula61_Parameters"]["version"] == "MF-Tyre 6.1 (FITTYP 61)"
    for r in doc["runs"]:
        m = json.loads((out / "runs" / r["tire"] / "horizontal8__dynCLC" /
                        "metrics.json").read_text())
        assert m["overrides"]["tire.file"] in ("wmds_pac2002.tir", str(DATA / MF61))
        assert r["ay_rms_m_s2"] == m["errors"]["ay"]["rms"]
        assert r["perception_score"] == m["perception"]["score"]
        assert r["energy_j"] == m["actuators"]["energy_j"]
        assert r["finite"] and r["works"]
    # the two tires give different runs
    assert doc["runs"][0]["ay_rms_m_s2"] != doc["runs"][1]["ay_rms_m_s2"]
    assert sorted(s["rank"] for s in doc["ranking"]) == [1, 2]
    report = (out / "report.md").read_text()
    assert "## Ranking" in report and "| 1 | " in report
    for png in ("scores.png", "friction.png", "energy.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "1. " in capsys.readouterr().out


@pytest.mark.parametrize(("suite", "cases"), [("paper", 24), ("urban", 18)])
def test_the_shipped_suites_give_one_job_per_tire_and_case(suite: str, cases: int) -> None:
    from wmds_service.regress.suite import load_suite, resolve_suite

    s = load_suite(resolve_suite(suite))
    tires = study_tires(["wmds_pac2002.tir", MF61])
    jobs = study_jobs(s, tires)
    assert len(jobs) == 2 * cases
    assert [j.params["tire.file"] for j in jobs[:cases]] == ["wmds_pac2002.tir"] * cases
    assert [(j.scenario, j.setup) for j in jobs[:cases]] == [
        (j.scenario, j.setup) for j in jobs[cases:]]
