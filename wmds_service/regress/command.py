"""``wmds regress``: run a suite, judge it, write JUnit and a report; exit code for CI.

    wmds regress --suite S [--baseline B] [--rtol 0.05] [--update-baseline] [--junit FILE]
                 [--report DIR] [--server URL] [--jobs N]

Exit codes: 0 every case passes (and every finding is reproduced); 1 a regression (an
expectation not met, a metric worse than the baseline, a finding not reproduced); 2 a bad suite
or baseline, refused before anything runs (the message names file, line, key and the valid
choices); 3 infrastructure: the server unreachable or refusing the key (401), a case that
failed to run.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from wmds_service.regress.suite import (
    EXIT_BAD_INPUT,
    EXIT_INFRA,
    EXIT_OK,
    EXIT_REGRESSION,
    SuiteError,
)

DESCRIPTION = __doc__


def _rtol(raw: str) -> float:
    try:
        v = float(raw)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {raw!r}") from None
    if not math.isfinite(v) or v < 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {raw!r}")
    return v


def _jobs(raw: str) -> int:
    try:
        v = int(raw)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {raw!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {raw!r}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``wmds regress``."""
    from wmds_service.regress.compare import DEFAULT_RTOL
    from wmds_service.regress.suite import shipped_suites

    names = ", ".join(shipped_suites()) or "none found"
    parser.add_argument("--suite", required=True,
                        help=f"a shipped suite ({names}) or a path to a suite TOML file")
    parser.add_argument("--baseline", type=Path, default=None,
                        help="baseline JSON (default: the suite's <name>.json next to it)")
    parser.add_argument("--rtol", type=_rtol, default=DEFAULT_RTOL,
                        help="relative tolerance against the baseline (default "
                        f"{DEFAULT_RTOL:g}); each metric family also has an absolute floor")
    parser.add_argument("--update-baseline", action="store_true",
                        help="write the baseline from this run (only if every expectation "
                        "holds)")
    parser.add_argument("--junit", type=Path, default=None, help="write JUnit XML here")
    parser.add_argument("--report", type=Path, default=None,
                        help="write report.md (table, a plot per failing case) and each "
                        "case's metrics.json into this folder")
    parser.add_argument("--server", default=None, metavar="URL",
                        help="run the cases as jobs of a running `wmds serve` "
                        "(key: $WMDS_API_KEY)")
    parser.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                        help="cases at a time (default: all cores; with --server the "
                        "server's worker count)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT|local:N",
                        help="run the cases on a Dask cluster: a running scheduler, or local:N "
                        "for a LocalCluster of N processes (needs wmds[dask])")


def _err(msg: str) -> None:
    print(f"wmds regress: {msg}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``wmds regress`` with parsed ``args``; returns the exit code."""
    from wmds_service.errors import InputError
    from wmds_service.regress.baseline import load_baseline, write_baseline
    from wmds_service.regress.compare import FindingVerdict, evaluate_finding, judge_case
    from wmds_service.regress.junit import junit_tree, write_junit
    from wmds_service.regress.report import print_table, write_report
    from wmds_service.regress.runner import InfrastructureError, run_local, run_server
    from wmds_service.regress.suite import default_baseline, load_suite, resolve_suite

    try:
        suite = load_suite(resolve_suite(args.suite))
        if args.server is not None:
            import urllib.parse

            url = urllib.parse.urlsplit(args.server)
            if url.scheme not in ("http", "https") or not url.netloc:
                raise SuiteError(args.server, 0, "--server",
                                 "expected a URL http://HOST:PORT", ("http", "https"))
            tr = [c for c in suite.cases if c.trajectory is not None]
            if tr:
                raise SuiteError(suite.path, tr[0].line, f"case {tr[0].name}.trajectory",
                                 "uploaded-trajectory cases run locally only, not with "
                                 "--server")
        if args.scheduler is not None:
            if args.server is not None:
                raise InputError("--scheduler", "cannot be combined with --server (the server "
                                 "has its own WMDS_DASK_SCHEDULER)")
            from wmds_service.scaleout.cluster import parse_scheduler, require_distributed

            parse_scheduler(args.scheduler)
            require_distributed()
        bpath = args.baseline if args.baseline is not None else default_baseline(suite.path)
        baseline: dict[str, Any] | None = None
        if bpath.exists() or args.baseline is not None:
            baseline = load_baseline(bpath, suite)
    except (SuiteError, InputError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT

    t0 = time.monotonic()
    mode = f"server {args.server}" if args.server else \
        f"dask {args.scheduler}" if args.scheduler else \
        f"local, {args.jobs or os.cpu_count()} processes"
    print(f"wmds regress: suite {suite.name} ({len(suite.cases)} cases, {mode})",
          file=sys.stderr)
    try:
        if args.server is not None:
            runs = run_server(suite, args.server, jobs=args.jobs)
        else:
            runs = run_local(suite, workers=args.jobs, report_dir=args.report,
                             progress=sys.stderr.isatty(), scheduler=args.scheduler)
    except InfrastructureError as exc:
        _err(str(exc))
        return EXIT_INFRA
    wall = time.monotonic() - t0

    compare_to = None if args.update_baseline else baseline
    verdicts = [judge_case(r.case, r.metrics, r.signals, r.error,
                           None if compare_to is None else compare_to.get(r.case.name),
                           args.rtol) for r in runs]
    values = {v.name: v.values for v in verdicts if v.status != "error"}
    findings = []
    for f in suite.findings:
        ok, texts = evaluate_finding(f, values)
        findings.append(FindingVerdict(f.id, f.rule, ok, texts, f.known_failure))
    if args.junit is not None:
        write_junit(args.junit, junit_tree(suite.name, verdicts, runs, findings, wall))
    report = None
    if args.report is not None:
        report = write_report(args.report, suite.name, suite.path, verdicts, runs, findings,
                              baseline=None if compare_to is None else bpath, rtol=args.rtol,
                              mode=mode, wall_s=wall)
    print_table(suite.name, verdicts, findings, wall_s=wall, report=report, junit=args.junit,
                out=sys.stdout)
    if any(v.status == "error" for v in verdicts):
        for v in verdicts:
            if v.status == "error":
                _err(f"case {v.name} did not run: {v.error}")
        return EXIT_INFRA
    bad = any(v.status != "pass" for v in verdicts) or any(f.bad for f in findings)
    if args.update_baseline:
        if bad:
            _err(f"baseline not written: expectations or findings fail ({bpath})")
            return EXIT_REGRESSION
        write_baseline(bpath, suite, runs)
        print(f"baseline written: {bpath}")
    return EXIT_REGRESSION if bad else EXIT_OK
