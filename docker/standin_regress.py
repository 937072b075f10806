"""Stand-in for ``wmds regress --server`` while the image has no ``wmds regress``.

Used by ``docker/compose_test.sh`` only (mounted into the regression container), to prove the
compose infrastructure — health wait, loopback networking, API key, JUnit on a volume, exit code
through ``docker compose up --exit-code-from regression`` — before the real command lands. It
understands the subset of the suite format it needs: ``[suite] name``, ``[suite.expect]`` and
``[[case]]`` with ``scenario``, ``setup``, optional ``name``, ``duration_s``, ``params`` and
``expect`` (``min`` / ``max`` / ``equals`` on dotted ``metrics.json`` keys). No baseline.

    python3 standin_regress.py --server URL --suite FILE --junit FILE --report DIR

Exit codes as ``wmds regress``: 0 all pass, 1 an expectation not met, 2 a bad suite,
3 infrastructure (server unreachable, key refused, a job that did not succeed).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import tomllib
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr


class Infra(Exception):
    """The server could not run the suite (exit 3)."""


def _request(server: str, method: str, path: str, body: dict[str, Any] | None = None) -> Any:
    headers = {"Content-Type": "application/json"}
    key = os.environ.get("WMDS_API_KEY")
    if key:
        headers["Authorization"] = f"Bearer {key}"
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(server.rstrip("/") + path, data=data, method=method,
                                 headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=30) as reply:
            return json.loads(reply.read())
    except urllib.error.HTTPError as exc:
        raise Infra(f"{method} {path}: HTTP {exc.code} {exc.read()[:300]!r}") from None
    except OSError as exc:
        raise Infra(f"{method} {path}: server {server} unreachable: {exc}") from None


def _lookup(metrics: dict[str, Any], key: str) -> Any:
    value: Any = metrics
    for part in key.split("."):
        if isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        elif isinstance(value, dict) and part in value:
            value = value[part]
        else:
            return None
    return value


def _judge(metrics: dict[str, Any], expect: dict[str, dict[str, Any]]) -> list[str]:
    failures = []
    for key, bound in expect.items():
        value = _lookup(metrics, key)
        if value is None:
            failures.append(f"{key}: not in metrics.json")
            continue
        if "equals" in bound and value != bound["equals"]:
            failures.append(f"{key} = {value!r}, expected {bound['equals']!r}")
        if "max" in bound and not (isinstance(value, (int, float))
                                   and math.isfinite(value) and value <= bound["max"]):
            failures.append(f"{key} = {value!r} > max {bound['max']!r}")
        if "min" in bound and not (isinstance(value, (int, float))
                                   and math.isfinite(value) and value >= bound["min"]):
            failures.append(f"{key} = {value!r} < min {bound['min']!r}")
    return failures


def _load_suite(path: Path) -> tuple[str, list[dict[str, Any]]]:
    try:
        suite = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SystemExit(f"{path}: {exc}") from None
    common = suite.get("suite", {}).get("expect", {})
    cases = []
    for n, case in enumerate(suite.get("case", [])):
        unknown = set(case) - {"name", "scenario", "setup", "duration_s", "params", "expect"}
        if unknown or "scenario" not in case or "setup" not in case:
            raise SystemExit(f"{path}: case {n + 1}: needs scenario and setup, unknown keys "
                             f"{sorted(unknown)}")
        for key, bound in {**common, **case.get("expect", {})}.items():
            if not isinstance(bound, dict) or not set(bound) <= {"min", "max", "equals"}:
                raise SystemExit(f"{path}: case {n + 1}: expectation {key} = {bound!r} "
                                 "(valid: min, max, equals)")
        cases.append({**case, "name": case.get("name", f"{case['scenario']}/{case['setup']}"),
                      "expect": {**common, **case.get("expect", {})}})
    if not cases:
        raise SystemExit(f"{path}: no [[case]]")
    return suite.get("suite", {}).get("name", path.stem), cases


def _submit(server: str, case: dict[str, Any]) -> str:
    body = {"scenario": case["scenario"], "setup": case["setup"],
            "duration_s": case.get("duration_s"), "params": case.get("params", {})}
    job_id: str = _request(server, "POST", "/v1/jobs", body)["id"]
    return job_id


def _metrics(server: str, case: dict[str, Any], job_id: str) -> dict[str, Any]:
    """Wait for the job, then its metrics.json."""
    job = _request(server, "GET", f"/v1/jobs/{job_id}")
    while job["status"] in ("queued", "running"):
        time.sleep(0.5)
        job = _request(server, "GET", f"/v1/jobs/{job_id}")
    if job["status"] != "succeeded":
        raise Infra(f"case {case['name']}: job {job_id} {job['status']}: {job.get('error')}")
    metrics: dict[str, Any] = _request(server, "GET", f"/v1/jobs/{job_id}/metrics")
    return metrics


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--suite", required=True, type=Path)
    ap.add_argument("--junit", required=True, type=Path)
    ap.add_argument("--report", required=True, type=Path)
    args = ap.parse_args()
    try:
        name, cases = _load_suite(args.suite)
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    results = []
    try:
        # every case is queued at once: the service runs them on its workers
        jobs = [(case, _submit(args.server, case), time.monotonic()) for case in cases]
        for case, job_id, t0 in jobs:
            metrics = _metrics(args.server, case, job_id)
            results.append((case, _judge(metrics, case["expect"]), time.monotonic() - t0))
            print(f"{case['name']:<32} {'FAIL' if results[-1][1] else 'pass'}", flush=True)
    except Infra as exc:
        print(f"infrastructure: {exc}", file=sys.stderr)
        return 3
    failed = sum(1 for _, f, _ in results if f)
    lines = [f'<testsuite name={quoteattr(name)} tests="{len(results)}" failures="{failed}">']
    for case, failures, seconds in results:
        lines.append(f"  <testcase classname={quoteattr(name)} name={quoteattr(case['name'])}"
                     f' time="{seconds:.3f}">')
        if failures:
            lines.append(f"    <failure message={quoteattr('; '.join(failures))}>"
                         f"{escape(chr(10).join(failures))}</failure>")
        lines.append("  </testcase>")
    lines.append("</testsuite>")
    args.junit.parent.mkdir(parents=True, exist_ok=True)
    args.junit.write_text('<?xml version="1.0" encoding="utf-8"?>\n<testsuites>\n'
                          + "\n".join(lines) + "\n</testsuites>\n")
    args.report.mkdir(parents=True, exist_ok=True)
    (args.report / "report.md").write_text(
        f"# {name} (stand-in)\n\n| case | result |\n|---|---|\n" + "".join(
            f"| {c['name']} | {'; '.join(f) if f else 'pass'} |\n" for c, f, _ in results))
    print(f"{len(results) - failed}/{len(results)} cases pass; JUnit {args.junit}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
