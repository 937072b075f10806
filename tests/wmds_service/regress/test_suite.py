"""Suite files: the model, the shipped suites, and every bad input refused with exit 2 and a
message naming file, line, key and the valid choices, before anything runs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from wmds_service.regress.baseline import load_baseline
from wmds_service.regress.suite import (
    SuiteError,
    default_baseline,
    load_suite,
    resolve_suite,
    shipped_suites,
    suite_dir,
)
from wmds_service.runner import list_scenarios
from wmds_service.studies.reproduce import NOMINAL_C_ALPHA, reproduce_jobs

HEAD = '''[suite]
name = "t"

[[case]]
scenario = "horizontal8"
setup = "dynCLC"
duration_s = 2.0
'''  # the case's fields end on line 7


def test_a_suite_parses_to_cases_with_defaults_bounds_and_lines(write_suite):
    path = write_suite('''[suite]
name = "t"
duration_s = 3.0

[suite.expect]
"finite" = { equals = true }
"errors.ay.rms" = { max = 1.0 }

[[case]]
scenario = "horizontal8"
setup = "dynCLC"
params = { "tire.cornering_stiffness_scale" = 0.6 }

[case.expect]
"errors.ay.rms" = { max = 0.3, rtol = 0.1 }
"workspace.max_distance_m" = { min = 0.5, baseline = false }

[[case]]
name = "tj"
scenario = "tjunction"
setup = "kinOLC"
duration_s = 5
''')
    s = load_suite(path)
    assert s.name == "t" and [c.name for c in s.cases] == ["horizontal8/dynCLC", "tj"]
    a, b = s.cases
    assert a.line == 9 and b.line == 18
    assert a.duration_s == 3.0 and b.duration_s == 5.0
    assert a.params == {"tire.cornering_stiffness_scale": 0.6}
    assert a.expect["errors.ay.rms"].max == 0.3 and a.expect["errors.ay.rms"].rtol == 0.1
    assert a.expect["errors.ay.rms"].line == 15
    assert a.expect["workspace.max_distance_m"].baseline is False
    assert a.expect["finite"].equals is True  # the suite's expectation reaches every case
    assert b.expect["errors.ay.rms"].max == 1.0 and "workspace.max_distance_m" not in b.expect
    assert a.spec() == {"scenario": "horizontal8", "trajectory": None, "setup": "dynCLC",
                        "duration_s": 3.0, "params": {"tire.cornering_stiffness_scale": 0.6}}


BAD = [
    # (text after HEAD, line, key, message part, a valid choice)
    ('scenario_x = 1\n', 8, "case[0].scenario_x", "unknown key", "trajectory"),
    ('params = { "tire.nope" = 1.0 }\n', 8, "case[0].params.tire.nope", "unknown parameter",
     "tire.cornering_stiffness_scale"),
    ('expect = { "errors.ay.rmss" = { max = 0.3 } }\n', 8, "case[0].expect.errors.ay.rmss",
     "unknown metric key", "errors.ay.rms"),
    ('expect = { "errors.ay.rms" = { max = nan } }\n', 8, "case[0].expect.errors.ay.rms.max",
     "must be finite", None),
    ('expect = { "errors.ay.rms" = { max = 0.1, min = 0.2 } }\n', 8,
     "case[0].expect.errors.ay.rms", "min 0.2 > max 0.1", None),
    ('expect = { "errors.ay.rms" = { below = 0.1 } }\n', 8,
     "case[0].expect.errors.ay.rms.below", "unknown key", "rtol"),
    ('expect = { "finite" = { max = 1 } }\n', 8, "case[0].expect.finite",
     "takes only 'equals'", "equals"),
    ('params = { "tire.cornering_stiffness_scale" = inf }\n', 8,
     "case[0].params.tire.cornering_stiffness_scale", "must be finite", None),
    ('\n[[case]]\nscenario = "horizontal8"\nsetup = "dynCLC"\n', 9, "case[1].name",
     "duplicate case name 'horizontal8/dynCLC' (first at line 4)", None),
    ('\n[[finding]]\nid = "f"\nchecks = [\n  { case = "nope", metric = "derived.score", '
     'op = "<", value = 1.0 },\n]\n', 12, "finding[0].checks[0].case", "unknown case 'nope'",
     "horizontal8/dynCLC"),
    ('\n[[finding]]\nid = "f"\nchecks = [\n  { case = "horizontal8/dynCLC", metric = '
     '"derived.score", op = "<<", value = 1.0 },\n]\n', 12, "finding[0].checks[0].op",
     "unknown operator", "<="),
]


@pytest.mark.parametrize(("tail", "line", "key", "message", "choice"), BAD)
def test_bad_suites_exit_2_naming_file_line_key_and_choices(
        regress, write_suite, tmp_path, tail, line, key, message, choice):
    path = write_suite(HEAD + tail)
    r = regress("--suite", str(path), "--report", str(tmp_path / "rep"))
    assert r.rc == 2, r
    assert f"{path}:{line}: {key}: " in r.err, r.err
    assert message in r.err
    if choice is not None:
        assert "(valid: " in r.err and choice in r.err.split("(valid: ", 1)[1]
    assert "Traceback" not in r.err
    assert not (tmp_path / "rep").exists()  # refused before anything ran


@pytest.mark.parametrize(("field", "value", "line", "choice"), [
    ("scenario", "nowhere", 5, "sumo-right-turn"),
    ("setup", "dynXLC", 6, "kinOLC"),
    ("duration_s", "-1.0", 7, None),
])
def test_bad_case_fields_name_their_line(regress, write_suite, field, value, line, choice):
    text = HEAD.replace(
        {"scenario": '"horizontal8"', "setup": '"dynCLC"', "duration_s": "2.0"}[field],
        value if field == "duration_s" else f'"{value}"', 1)
    path = write_suite(text)
    r = regress("--suite", str(path))
    assert r.rc == 2
    assert f"{path}:{line}: case[0].{field}: " in r.err, r.err
    if choice is not None:
        assert choice in r.err.split("(valid: ", 1)[1]


def test_toml_syntax_error_names_its_line(regress, write_suite):
    path = write_suite(HEAD + 'expect = { "errors.ay.rms" = { max = } }\n')
    r = regress("--suite", str(path))
    assert r.rc == 2 and f"{path}:8: TOML syntax" in r.err, r.err


def test_missing_suite_name_lists_the_shipped_suites(regress):
    r = regress("--suite", "no-such-suite")
    assert r.rc == 2
    assert "no-such-suite: --suite: no such shipped suite or suite file" in r.err
    assert "paper" in r.err and "urban" in r.err


def test_a_baseline_of_another_suite_is_refused(regress, write_suite, tmp_path):
    path = write_suite(HEAD)
    b = tmp_path / "other.json"
    b.write_text(json.dumps({"format": 1, "suite": "urban", "cases": {}}, indent=1))
    r = regress("--suite", str(path), "--baseline", str(b), "--report", str(tmp_path / "rep"))
    assert r.rc == 2
    assert f"{b}:3: suite: baseline of suite 'urban', not of 't'" in r.err, r.err
    assert "(valid: t)" in r.err
    assert not (tmp_path / "rep").exists()
    # the default baseline next to the suite is checked the same way
    default_baseline(path).write_text(b.read_text())
    assert regress("--suite", str(path)).rc == 2


def test_a_bad_baseline_value_names_case_and_key(write_suite, tmp_path):
    s = load_suite(write_suite(HEAD))
    b = tmp_path / "b.json"
    b.write_text(json.dumps({"format": 1, "suite": "t", "cases": {"horizontal8/dynCLC": {
        "spec": {}, "values": {"errors.ay.rms": "x"}}}}, indent=1))
    with pytest.raises(SuiteError, match=r"b.json:5: cases.horizontal8/dynCLC.values."
                       r"errors.ay.rms: expected a finite number"):
        load_baseline(b, s)


def test_trajectory_cases_are_refused_with_server(regress, write_suite, tmp_path):
    csv = tmp_path / "drive.csv"
    csv.write_text("t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s\n0,0,0,0\n1,0.5,0,0\n2,0.5,0,0\n")
    path = write_suite('[suite]\nname = "t"\n\n[[case]]\ntrajectory = "drive.csv"\n'
                       'setup = "dynCLC"\n')
    assert load_suite(path).cases[0].name == "drive/dynCLC"
    r = regress("--suite", str(path), "--server", "http://127.0.0.1:9")
    assert r.rc == 2 and f"{path}:4:" in r.err and "run locally only" in r.err


def test_shipped_suites_are_found_through_suite_dir():
    assert {"paper", "urban"} <= set(shipped_suites())
    assert resolve_suite("urban") == suite_dir() / "urban.toml"


def test_urban_is_every_traffic_scenario_with_dynclc_and_kinolc():
    s = load_suite(resolve_suite("urban"))
    traffic = [i.name for i in list_scenarios() if i.source in ("sumo", "highway-env")]
    assert len(traffic) >= 9
    assert sorted((c.scenario, c.setup) for c in s.cases) == sorted(
        (sc, st) for sc in traffic for st in ("dynCLC", "kinOLC"))


def test_paper_is_the_reproduce_matrix_with_its_findings():
    s = load_suite(resolve_suite("paper"))
    want = sorted((j.scenario, j.setup, round(NOMINAL_C_ALPHA * float(
        j.params.get("tire.cornering_stiffness_scale", 1.0)))) for j in reproduce_jobs())
    got = sorted((c.scenario, c.setup, round(NOMINAL_C_ALPHA * c.params.get(
        "tire.cornering_stiffness_scale", 1.0))) for c in s.cases)
    assert got == want
    assert {f.id for f in s.findings} == {
        "closed_loop_beats_open_loop", "dynamic_beats_kinematic_on_horizontal8",
        "kinOLC_drifts_dynCLC_does_not", "higher_dynamics_raise_errors",
        "stiffer_tire_changes_little", "40kN_works_closed_loop",
        "40kN_not_both_open_loop_work", "16kN_fails_even_closed_loop"}


@pytest.mark.parametrize("name", ["paper", "urban"])
def test_shipped_baselines_belong_to_their_suite_and_match_its_cases(name):
    s = load_suite(resolve_suite(name))
    cases = load_baseline(default_baseline(s.path), s)
    assert sorted(cases) == sorted(c.name for c in s.cases)
    for c in s.cases:
        assert cases[c.name]["spec"] == c.spec(), c.name
        assert all(isinstance(v, bool) or math.isfinite(v)
                   for v in cases[c.name]["values"].values())


def test_suite_dir_is_next_to_the_scenarios():
    assert suite_dir() == Path(__file__).resolve().parents[3] / "scenarios" / "suites"


def test_a_case_names_a_tire_shipped_or_relative_to_the_suite(write_suite, tmp_path):
    src = Path(__file__).resolve().parents[2] / "data" / "MagicFormula61_Parameters.tir"
    (tmp_path / "tires").mkdir()
    (tmp_path / "tires" / "mine.tir").write_bytes(src.read_bytes())
    path = write_suite(HEAD + 'params = { "tire.file" = "tires/mine.tir" }\n\n[[case]]\n'
                       'name = "shipped"\nscenario = "horizontal8"\nsetup = "kinCLC"\n'
                       'params = { "tire.file" = "MagicFormula62_Parameters.tir" }\n')
    a, b = load_suite(path).cases
    assert a.params["tire.file"] == str((tmp_path / "tires" / "mine.tir").resolve())
    assert a.spec()["params"] == {"tire.file": "mine.tir"}  # no machine path in a baseline
    assert b.params["tire.file"] == "MagicFormula62_Parameters.tir"


@pytest.mark.parametrize(("value", "message"), [
    ('"tires/none.tir"', "no such tire file"),
    ('"bad.tir"', "unsupported FITTYP 5"),
    ("1.0", "expected a string"),
])
def test_a_bad_tire_in_a_case_names_the_line(regress, write_suite, tmp_path, value, message):
    src = Path(__file__).resolve().parents[2] / "data" / "MagicFormula61_Parameters.tir"
    (tmp_path / "bad.tir").write_bytes(src.read_bytes().replace(b"= 61 ", b"= 5 ", 1))
    path = write_suite(HEAD + f'params = {{ "tire.file" = {value} }}\n')
    r = regress("--suite", str(path))
    assert r.rc == 2, r
    assert f"{path}:8: case[0].params.tire.file: " in r.err, r.err
    assert message in r.err
