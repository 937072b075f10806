"""The ``wmds`` console script (``api.cli:main``): the service commands plus ``serve``."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from api.cli import COMMANDS, SERVE, main, serve_main
from wmds_service.cli import registry

ROOT = Path(__file__).resolve().parents[2]


def test_console_script_points_here() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert project["project"]["scripts"] == {"wmds": "api.cli:main"}


def test_serve_is_added_to_every_service_command() -> None:
    assert COMMANDS == (*registry.COMMANDS, SERVE)
    assert len({c.name for c in COMMANDS}) == len(COMMANDS)


def test_help_names_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for name in ("run", "scenarios", "setups", "params", "reproduce", "regress", "sweep", "bench",
                 "scenarios-report", "tune", "serve"):
        assert f"    {name} " in out, name


@pytest.mark.parametrize("entry", [main, serve_main])
def test_public_bind_without_key_exits_2(
    entry: object, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
) -> None:
    monkeypatch.delenv("WMDS_API_KEY", raising=False)
    monkeypatch.delenv("WMDS_INSECURE", raising=False)
    argv = ["--host", "0.0.0.0", "--port", "1", "--data-dir", str(tmp_path)]
    assert callable(entry)
    assert entry(["serve", *argv] if entry is main else argv) == 2
    assert "wmds serve: refusing to listen on 0.0.0.0 without an API key" in (
        capsys.readouterr().err)


def test_python_m_api_serves_only(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "api", "--help"], capture_output=True,
                          text=True, cwd=ROOT, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: python -m api [-h] [--host HOST] [--port PORT]")


def test_broken_service_command_breaks_the_console_script() -> None:
    code = ("import sys; sys.modules['wmds_service.cli.bench'] = None; "
            "from api.cli import main; main(['--help'])")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, check=False)
    assert proc.returncode == 1
    assert "ModuleNotFoundError" in proc.stderr and "wmds_service.cli.bench" in proc.stderr
