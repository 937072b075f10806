"""``wmds bench``: the machinery runs and reports every figure with the right type.

Functional only: a 2 s bench in a fresh process (the bench pins its process to one CPU, which
must not leak into the test process). No timing assertions: a loaded machine is slow, not wrong.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from wmds_service.studies.bench import _run_child, format_report

ROOT = Path(__file__).resolve().parents[3]
NUMBER = (int, float)


@pytest.fixture(scope="module")
def bench() -> dict:
    proc = subprocess.run(
        [sys.executable, "-m", "wmds_service.cli", "bench", "--json", "--duration", "2",
         "--repeats", "1", "--no-cold"],
        capture_output=True, text=True, cwd=ROOT, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_bench_reports_every_figure(bench: dict) -> None:
    for key in ("realtime_factor", "wall_s", "cpu_s", "compile_s", "metrics_s", "mcap_s",
                "plots_s", "peak_rss_mb", "baseline_rss_mb", "peak_rss_artifacts_mb",
                "us_per_tire_call"):
        assert isinstance(bench[key], NUMBER) and not isinstance(bench[key], bool), key
        assert bench[key] > 0.0, key
    assert isinstance(bench["mcap_bytes"], int) and bench["mcap_bytes"] > 0
    assert isinstance(bench["compile_cache_hit"], bool | None)
    assert isinstance(bench["peak_rss_ok"], bool)
    us = bench["us_per_step"]
    assert set(us) == {"tire", "motion_control", "plant", "loop"}
    for name, value in us.items():
        assert isinstance(value, float) and value > 0.0, name


def test_bench_describes_the_run(bench: dict) -> None:
    # the timed run and the fresh-process RSS run both cover the 2 s asked for, at 1 ms
    assert bench["scenario"] == "horizontal8" and bench["setup"] == "dynCLC"
    assert bench["n_steps"] == 2000 and bench["rss_steps"] == 2000
    assert bench["duration_s"] == pytest.approx(2.0)
    assert "compile_cold_s" not in bench  # --no-cold
    if bench["cpu_affinity"] is not None:
        assert len(bench["cpu_affinity"]) == 1


def test_bench_text_report(bench: dict) -> None:
    # the report without --json reads every figure it prints from the same result
    text = format_report(bench)
    assert text.splitlines()[0].startswith("horizontal8 x dynCLC: 2.0 s simulated, 2000 steps")
    assert f"real-time factor {bench['realtime_factor']:8.1f}" in text
    assert "fresh process    cold compile n/a" in text  # --no-cold


def test_compile_child_reports_first_call() -> None:
    # the fresh-process probe behind compile_cold_s / compile_cache_load_s (here on the
    # ordinary cache, so it is a cache load or a one-off compile)
    r = _run_child(["compile", "horizontal8", "dynCLC"])
    assert r["first_call_s"] > 0.0 and r["import_s"] > 0.0
    assert isinstance(r["cache_hit"], bool | None)
