"""``wmds sweep``: a tiny grid in worker processes writes its summary and one folder per run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def test_sweep_cli_writes_summary(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "wmds_service.cli", "sweep", "--scenario", "horizontal8",
         "--setup", "dynCLC,kinCLC", "--set", "tire.cornering_stiffness_scale=0.6,1",
         "--duration", "1", "--workers", "2", "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("4 runs in ") and ", 0 failed; wrote " in proc.stdout
    rows = json.loads((out / "summary.json").read_text())
    assert len(rows) == 4
    assert {(r["setup"], r["param.tire.cornering_stiffness_scale"]) for r in rows} == {
        ("dynCLC", 0.6), ("dynCLC", 1), ("kinCLC", 0.6), ("kinCLC", 1)}
    assert all(r["error"] == "" and r["errors.ay.rms"] >= 0.0 for r in rows)
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["scenario", "setup", "param.tire.cornering_stiffness_scale"]
    assert len(list((out / "runs").glob("*/*/metrics.json"))) == 4
