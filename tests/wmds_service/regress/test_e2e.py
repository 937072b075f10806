"""``wmds regress`` end to end: a tiny suite (two 5 s cases) run locally on the sweep pool and
through a real ``wmds serve`` subprocess; baseline written and compared; an impossible
expectation exits 1 naming the case; infrastructure failures exit 3 without a traceback."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

TINY = '''[suite]
name = "tiny"
duration_s = 5.0

[suite.expect]
"finite" = { equals = true }

[[case]]
scenario = "horizontal8"
setup = "dynCLC"
expect = { "errors.ay.rms" = { max = 0.5 } }

[[case]]
name = "tj-kin"
scenario = "tjunction"
setup = "kinOLC"
'''
IMPOSSIBLE = TINY.replace('"errors.ay.rms" = { max = 0.5 }', '"errors.ay.rms" = { max = 0.0 }')


def _junit(path):
    root = ET.parse(path).getroot()
    return {tc.get("name"): tc for tc in root.iter("testcase")}


def test_local_run_passes_writes_junit_report_and_baseline_then_compares(
        regress, write_suite, tmp_path):
    suite = write_suite(TINY, "tiny")
    r = regress("--suite", str(suite), "--jobs", "2", "--update-baseline",
                "--junit", str(tmp_path / "j.xml"), "--report", str(tmp_path / "rep"))
    assert r.rc == 0, r
    assert "baseline written" in r.out and "suite tiny: 2 passed, 0 failed" in r.out
    assert "horizontal8/dynCLC" in r.out and "tj-kin" in r.out
    base = json.loads((tmp_path / "tiny.json").read_text())
    assert base["suite"] == "tiny" and sorted(base["cases"]) == ["horizontal8/dynCLC",
                                                                 "tj-kin"]
    ay = base["cases"]["horizontal8/dynCLC"]["values"]["errors.ay.rms"]
    assert 0.0 < ay < 0.5
    metrics = json.loads((tmp_path / "rep" / "runs" / "horizontal8__dynCLC" /
                          "metrics.json").read_text())
    assert metrics["errors"]["ay"]["rms"] == ay and metrics["duration_s"] == pytest.approx(5.0)
    tcs = _junit(tmp_path / "j.xml")
    assert sorted(tcs) == ["horizontal8/dynCLC", "tj-kin"]
    assert all(t.get("classname") == "tiny" and t.find("failure") is None
               for t in tcs.values())
    assert "report: " in r.out and (tmp_path / "rep" / "report.md").is_file()

    # the same run against its baseline: deterministic, so it passes (in this process)
    r = regress("--suite", str(suite), "--jobs", "1")
    assert r.rc == 0, r

    # a baseline with half the error: now the run is worse than the baseline -> exit 1
    base["cases"]["horizontal8/dynCLC"]["values"]["errors.ay.rms"] = ay / 2
    (tmp_path / "better.json").write_text(json.dumps(base))
    r = regress("--suite", str(suite), "--jobs", "1", "--baseline",
                str(tmp_path / "better.json"), "--junit", str(tmp_path / "j2.xml"))
    assert r.rc == 1
    fail = _junit(tmp_path / "j2.xml")["horizontal8/dynCLC"].find("failure")
    assert fail is not None and fail.get("message", "").startswith(
        f"errors.ay.rms = {ay:.6g} > baseline {ay / 2:.6g}")
    # a baseline with twice the error: a smaller error is never a regression
    base["cases"]["horizontal8/dynCLC"]["values"]["errors.ay.rms"] = ay * 2
    (tmp_path / "worse.json").write_text(json.dumps(base))
    assert regress("--suite", str(suite), "--jobs", "1", "--baseline",
                   str(tmp_path / "worse.json")).rc == 0


def test_an_impossible_expectation_exits_1_and_names_the_case(regress, write_suite, tmp_path):
    suite = write_suite(IMPOSSIBLE, "tiny")
    r = regress("--suite", str(suite), "--jobs", "1", "--junit", str(tmp_path / "j.xml"),
                "--report", str(tmp_path / "rep"), "--update-baseline")
    assert r.rc == 1
    assert "baseline not written" in r.err and not (tmp_path / "tiny.json").exists()
    line = next(x for x in r.out.splitlines() if x.startswith("horizontal8/dynCLC"))
    assert "FAIL: errors.ay.rms = " in line and "> max 0" in line
    tcs = _junit(tmp_path / "j.xml")
    fail = tcs["horizontal8/dynCLC"].find("failure")
    assert fail is not None and "errors.ay.rms" in fail.get("message", "")
    assert "max 0" in fail.get("message", "") and tcs["tj-kin"].find("failure") is None
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "### horizontal8/dynCLC" in md
    assert "![horizontal8/dynCLC](plots/horizontal8__dynCLC.png)" in md
    assert (tmp_path / "rep" / "plots" / "horizontal8__dynCLC.png").stat().st_size > 1000


def test_server_run_passes_and_matches_the_local_baseline(
        regress, write_suite, tmp_path, server, monkeypatch):
    suite = write_suite(TINY, "tiny")
    assert regress("--suite", str(suite), "--jobs", "1", "--update-baseline").rc == 0
    monkeypatch.setenv("WMDS_API_KEY", server.key)
    r = regress("--suite", str(suite), "--server", server.url, "--jobs", "2",
                "--junit", str(tmp_path / "j.xml"), "--report", str(tmp_path / "rep"),
                "--rtol", "0")
    assert r.rc == 0, r  # the server's runs equal the local baseline (deterministic)
    assert "suite tiny: 2 passed" in r.out
    assert sorted(_junit(tmp_path / "j.xml")) == ["horizontal8/dynCLC", "tj-kin"]
    # an impossible expectation through the server: exit 1, the case named
    bad = write_suite(IMPOSSIBLE.split("\n[[case]]\nname = \"tj-kin\"")[0], "bad")
    r = regress("--suite", str(bad), "--server", server.url, "--junit", str(tmp_path / "b.xml"))
    assert r.rc == 1
    assert _junit(tmp_path / "b.xml")["horizontal8/dynCLC"].find("failure") is not None


def test_server_with_a_wrong_key_exits_3_without_traceback(
        regress, write_suite, server, monkeypatch):
    suite = write_suite(TINY, "tiny")
    monkeypatch.setenv("WMDS_API_KEY", "wrong-key")
    r = regress("--suite", str(suite), "--server", server.url)
    assert r.rc == 3
    assert "401 Unauthorized" in r.err and "WMDS_API_KEY" in r.err
    assert "Traceback" not in r.err
    monkeypatch.delenv("WMDS_API_KEY")
    r = regress("--suite", str(suite), "--server", server.url)
    assert r.rc == 3 and "401" in r.err


def test_an_unreachable_server_exits_3(regress, write_suite):
    import socket

    with socket.socket() as s:  # a port with nothing listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = regress("--suite", str(write_suite(TINY, "tiny")), "--server",
                f"http://127.0.0.1:{port}")
    assert r.rc == 3 and "unreachable" in r.err and "Traceback" not in r.err


def test_a_case_that_fails_to_run_exits_3_and_is_an_error_in_junit(
        regress, write_suite, tmp_path, monkeypatch):
    import wmds_service.studies.sweep as sweep

    real = sweep.run_one

    def run_one(job):  # the job's run raises, as a diverging simulation would
        if job.scenario == "tjunction":
            return {"scenario": job.scenario, "setup": job.setup, "params": {},
                    "error": "RuntimeError: simulation diverged"}
        return real(job)

    monkeypatch.setattr(sweep, "run_one", run_one)
    r = regress("--suite", str(write_suite(TINY, "tiny")), "--jobs", "1",
                "--junit", str(tmp_path / "j.xml"))
    assert r.rc == 3
    assert "case tj-kin did not run: RuntimeError: simulation diverged" in r.err
    tcs = _junit(tmp_path / "j.xml")
    err = tcs["tj-kin"].find("error")
    assert err is not None and "diverged" in err.get("message", "")
    assert tcs["horizontal8/dynCLC"].find("error") is None


def test_a_malformed_server_url_is_bad_input(regress, write_suite):
    r = regress("--suite", str(write_suite(TINY, "tiny")), "--server", "127.0.0.1:8000")
    assert r.rc == 2 and "--server: expected a URL http://HOST:PORT" in r.err


def test_an_uploaded_trajectory_case_runs_locally(regress, write_suite, tmp_path):
    rows = ["t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s"]
    rows += [f"{0.1 * i:.1f},{0.5 if 10 <= i < 20 else 0.0},0,0" for i in range(31)]
    (tmp_path / "drive.csv").write_text("\n".join(rows) + "\n")
    suite = write_suite('[suite]\nname = "t"\n\n[[case]]\ntrajectory = "drive.csv"\n'
                        'setup = "dynCLC"\nexpect = { "errors.ax.rms" = { max = 0.5 } }\n')
    r = regress("--suite", str(suite), "--report", str(tmp_path / "rep"), "--jobs", "1")
    assert r.rc == 0, r
    assert "drive/dynCLC" in r.out
    assert (tmp_path / "rep" / "runs" / "drive__dynCLC" / "metrics.json").is_file()


def test_a_suite_runs_its_cases_on_the_tires_they_name(regress, write_suite, tmp_path):
    """A case's tire.file reaches the run: a path next to the suite and a shipped name give
    runs whose metrics record them, and differ from the default tire's."""
    src = Path(__file__).resolve().parents[2] / "data" / "MagicFormula61_Parameters.tir"
    (tmp_path / "mine.tir").write_bytes(src.read_bytes())
    suite = write_suite('[suite]\nname = "tires"\nduration_s = 1.0\n\n'
                        '[[case]]\nname = "default"\nscenario = "horizontal8"\nsetup = "dynCLC"\n\n'
                        '[[case]]\nname = "path"\nscenario = "horizontal8"\nsetup = "dynCLC"\n'
                        'params = { "tire.file" = "mine.tir" }\n\n'
                        '[[case]]\nname = "shipped"\nscenario = "horizontal8"\nsetup = "dynCLC"\n'
                        'params = { "tire.file" = "MagicFormula61_Parameters.tir" }\n', "tires")
    r = regress("--suite", str(suite), "--jobs", "1", "--report", str(tmp_path / "rep"),
                "--update-baseline")
    assert r.rc == 0, r
    base = json.loads((tmp_path / "tires.json").read_text())
    cases = base["cases"]
    assert cases["path"]["spec"]["params"] == {"tire.file": "mine.tir"}
    ay = {k: cases[k]["values"]["errors.ay.rms"] for k in ("default", "path", "shipped")}
    assert ay["path"] == ay["shipped"] != ay["default"]
