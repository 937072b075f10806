"""JUnit XML of a suite run: one ``testcase`` per case (``classname`` = the suite), a
``failure`` per regressed case naming metric, value and bound, an ``error`` per case that did
not run; the suite's findings, if any, as a second ``testsuite`` (``<suite>.findings``)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from wmds_service.regress.compare import CaseVerdict, FindingVerdict
from wmds_service.regress.runner import CaseRun


def _suite_element(name: str, tests: int, failures: int, errors: int,
                   time_s: float) -> ET.Element:
    return ET.Element("testsuite", {"name": name, "tests": str(tests),
                                    "failures": str(failures), "errors": str(errors),
                                    "skipped": "0", "time": f"{time_s:.3f}"})


def junit_tree(suite_name: str, verdicts: list[CaseVerdict], runs: list[CaseRun],
               findings: list[FindingVerdict], total_s: float) -> ET.ElementTree:
    root = ET.Element("testsuites", {"name": f"wmds regress {suite_name}"})
    fails = sum(v.status == "fail" for v in verdicts)
    errs = sum(v.status == "error" for v in verdicts)
    ts = _suite_element(suite_name, len(verdicts), fails, errs, total_s)
    for v, r in zip(verdicts, runs, strict=True):
        attrs = {"classname": suite_name, "name": v.name}
        if r.wall_s is not None:
            attrs["time"] = f"{r.wall_s:.3f}"
        tc = ET.SubElement(ts, "testcase", attrs)
        if v.status == "fail":
            first = v.failures[0]
            msg = first.message if len(v.failures) == 1 else \
                f"{first.message} (and {len(v.failures) - 1} more)"
            el = ET.SubElement(tc, "failure", {"message": msg, "type": first.kind})
            el.text = "\n".join(f"[{f.kind}] {f.message}" for f in v.failures)
        elif v.status == "error":
            el = ET.SubElement(tc, "error", {"message": v.error or "did not run",
                                             "type": "infrastructure"})
            el.text = v.error
        if v.notes:
            ET.SubElement(tc, "system-out").text = "\n".join(v.notes)
    root.append(ts)
    if findings:
        fname = f"{suite_name}.findings"
        fs = _suite_element(fname, len(findings), sum(f.bad for f in findings), 0, 0.0)
        fs.set("skipped", str(sum(not f.reproduced and not f.bad for f in findings)))
        for f in findings:
            tc = ET.SubElement(fs, "testcase", {"classname": fname, "name": f.id})
            if not f.reproduced and f.known_failure is not None:
                ET.SubElement(tc, "skipped", {"message": f"known not reproduced: "
                                                         f"{f.known_failure}"})
            elif not f.reproduced:
                failed = [c for c in f.checks if c.endswith("fails") or "missing" in c]
                el = ET.SubElement(tc, "failure", {
                    "message": f"not reproduced: {f.rule}; " + "; ".join(failed[:3]),
                    "type": "finding"})
                el.text = "\n".join(f.checks)
            ET.SubElement(tc, "system-out").text = "\n".join([f.rule, *f.checks])
        root.append(fs)
    root.set("tests", str(len(verdicts) + len(findings)))
    root.set("failures", str(fails + sum(f.bad for f in findings)))
    root.set("errors", str(errs))
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit(path: Path, tree: ET.ElementTree) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tree.write(tmp, encoding="utf-8", xml_declaration=True)
    tmp.replace(path)
    return path
