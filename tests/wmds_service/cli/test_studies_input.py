"""The study commands refuse bad input with exit 2 before any run starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from wmds_service.cli.registry import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["tune", "--ki-a", "4,x"], "--ki-a: expected comma-separated numbers, got '4,x'"),
        (["tune", "--ki-yaw", ""], "--ki-yaw: expected comma-separated numbers"),
        (["bench", "--repeats", "0"], "--repeats: must be >= 1, got 0"),
        (["sweep", "--scenario", "horizontal8", "--set", "tire.friction_scale"],
         "--set: expected key=v1,v2,..., got 'tire.friction_scale'"),
        (["sweep", "--scenario", "horizontal8,nope"], "unknown scenario 'nope'"),
        (["sweep", "--scenario", "horizontal8", "--setup", "dynCLC,fastCLC"], "fastCLC"),
        (["sweep", "--scenario", "horizontal8", "--set", "tire.bogus=1,2"],
         "params.tire.bogus"),
        (["scenarios-report", "--scenario", "tjunction,nope"], "unknown scenario 'nope'"),
    ],
)
def test_bad_input_exits_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)] if argv[0] != "bench" else argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmds: error: ") and message in err, err
    assert not out.exists()
