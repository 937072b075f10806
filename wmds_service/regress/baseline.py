"""A suite's baseline: the judged values of every case, in a JSON file named after the suite.

``{"format": 1, "suite": NAME, "suite_sha256": ..., "created_utc": ..., "cases": {CASE:
{"spec": {...}, "values": {metric key: value}}}}``. A baseline records its suite's name; one
from another suite is refused (exit 2) before anything runs.
"""

from __future__ import annotations

import datetime
import json
import math
from pathlib import Path
from typing import Any

from wmds_service.regress.compare import case_values
from wmds_service.regress.runner import CaseRun
from wmds_service.regress.suite import Suite, SuiteError

FORMAT = 1


def _line_of(text: str, needle: str) -> int:
    i = text.find(needle)
    return text.count("\n", 0, i) + 1 if i >= 0 else 0


def load_baseline(path: Path, suite: Suite) -> dict[str, dict[str, Any]]:
    """The per-case entries of ``path``; a bad file or one of another suite raises
    :class:`SuiteError` naming the file, line and key."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SuiteError(path, 0, "--baseline", f"cannot read: {exc.strerror or exc}") from exc
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise SuiteError(path, getattr(exc, "lineno", 0), "", f"not JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise SuiteError(path, 1, "", "expected a JSON object")
    if doc.get("format") != FORMAT:
        raise SuiteError(path, _line_of(text, '"format"'), "format",
                         f"unsupported baseline format {doc.get('format')!r}", (str(FORMAT),))
    if doc.get("suite") != suite.name:
        raise SuiteError(path, _line_of(text, '"suite"'), "suite",
                         f"baseline of suite {doc.get('suite')!r}, not of {suite.name!r} "
                         f"({suite.path})", (suite.name,))
    cases = doc.get("cases")
    if not isinstance(cases, dict):
        raise SuiteError(path, _line_of(text, '"cases"'), "cases", "expected an object")
    for name, entry in cases.items():
        line = _line_of(text, json.dumps(name))
        if not isinstance(entry, dict) or not isinstance(entry.get("values"), dict) or \
                not isinstance(entry.get("spec"), dict):
            raise SuiteError(path, line, f"cases.{name}", "expected {'spec', 'values'}")
        for k, v in entry["values"].items():
            if isinstance(v, bool):
                continue
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise SuiteError(path, line, f"cases.{name}.values.{k}",
                                 f"expected a finite number or true/false, got {v!r}")
    return cases


def write_baseline(path: Path, suite: Suite, runs: list[CaseRun]) -> Path:
    """Record every case's spec and values (all cases must have run)."""
    from wmds_service.outputs import atomic_write

    cases = {}
    for r in runs:
        assert r.metrics is not None, r.case.name
        values = case_values(r.metrics, r.signals)
        cases[r.case.name] = {"spec": r.case.spec(), "values": dict(sorted(values.items()))}
    doc = {"format": FORMAT, "suite": suite.name, "suite_sha256": suite.sha256,
           "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
           "cases": cases}
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")
    return path
