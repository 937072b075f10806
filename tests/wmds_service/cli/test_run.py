"""``wmds run``: a short run writes its artifacts; bad input exits 2 naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wmds_service.cli.registry import main


def test_short_run_writes_metrics(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["run", "--scenario", "horizontal8", "--setup", "kinCLC", "--duration", "0.5",
                 "--no-mcap", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert (metrics["scenario"], metrics["setup"]) == ("horizontal8", "kinCLC")
    assert metrics["duration_s"] == pytest.approx(0.5)
    assert not (tmp_path / "run.mcap").exists()
    out = capsys.readouterr().out
    assert "scenario horizontal8  setup kinCLC  duration 0.5 s" in out
    assert f"{metrics['errors']['ay']['rms']:8.3f}" in out
    assert out.rstrip().endswith(f"wrote {tmp_path}/metrics.json, plots")


def test_bad_input_exit_code(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["run", "--scenario", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'nope'" in err and "tjunction" in err
    assert main(["run", "--scenario", "tjunction", "--set", "pi.ki_ax_1_s=abc",
                 "--out", str(tmp_path)]) == 2
    assert "pi.ki_ax_1_s" in capsys.readouterr().err
    assert main(["run", "--scenario", "tjunction", "--set", "pi.ki_ax_1_s",
                 "--out", str(tmp_path)]) == 2
    assert "wmds: error: --set: expected key=value, got 'pi.ki_ax_1_s'" in capsys.readouterr().err
    assert main(["run", "--scenario", "tjunction", "--setup", "fastCLC",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "setup" in err and "dynCLC" in err
    assert not any(tmp_path.iterdir())  # nothing written for refused input


def test_scenario_and_trajectory_exclude_each_other(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--scenario", "tjunction", "--trajectory", "x.csv", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
