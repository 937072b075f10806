"""JUnit XML: parsed back, one testcase per case with classname = suite, failure messages
naming metric, value and bound; infrastructure errors and findings."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from wmds_service.regress.compare import CaseVerdict, Failure, FindingVerdict
from wmds_service.regress.junit import junit_tree, write_junit
from wmds_service.regress.runner import CaseRun
from wmds_service.regress.suite import Case


def test_junit_round_trip(tmp_path):
    cases = [Case(name=n, setup="dynCLC", scenario="horizontal8") for n in ("a", "b", "c")]
    verdicts = [
        CaseVerdict("a", "pass", [], ["no baseline for this case"], {}),
        CaseVerdict("b", "fail", [Failure("expectation", "errors.ay.rms",
                                          "errors.ay.rms = 0.41 > max 0.3"),
                                  Failure("baseline", "derived.score", "derived.score = 2")],
                    [], {}),
        CaseVerdict("c", "error", [], [], {}, "job 7 failed: boom"),
    ]
    runs = [CaseRun(case=c, wall_s=1.5) for c in cases]
    findings = [FindingVerdict("f1", "r1", True, ["x holds"]),
                FindingVerdict("f2", "r2", False, ["y fails"]),
                FindingVerdict("f3", "r3", False, ["z fails"], known_failure="known why")]
    path = write_junit(tmp_path / "j" / "junit.xml",
                       junit_tree("urban", verdicts, runs, findings, 12.0))
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("6", "2", "1")
    ts, fs = root.findall("testsuite")
    assert (ts.get("name"), ts.get("tests"), ts.get("failures"), ts.get("errors")) == (
        "urban", "3", "1", "1")
    tcs = ts.findall("testcase")
    assert [(t.get("classname"), t.get("name")) for t in tcs] == [
        ("urban", "a"), ("urban", "b"), ("urban", "c")]
    assert tcs[0].find("failure") is None and tcs[0].find("error") is None
    fail = tcs[1].find("failure")
    assert fail is not None
    assert fail.get("message") == "errors.ay.rms = 0.41 > max 0.3 (and 1 more)"
    assert "[baseline] derived.score = 2" in (fail.text or "")
    err = tcs[2].find("error")
    assert err is not None and err.get("message") == "job 7 failed: boom"
    assert tcs[0].get("time") == "1.500"
    assert fs.get("name") == "urban.findings" and fs.get("failures") == "1"
    assert fs.get("skipped") == "1"
    f = {t.get("name"): t for t in fs.findall("testcase")}
    assert f["f1"].find("failure") is None
    f2 = f["f2"].find("failure")
    assert f2 is not None and "not reproduced: r2" in (f2.get("message") or "")
    f3 = f["f3"].find("skipped")
    assert f3 is not None and f["f3"].find("failure") is None
    assert "known why" in (f3.get("message") or "")
