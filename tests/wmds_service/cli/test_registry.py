"""The command registry: every command module is listed, ``--help`` names them all, and a
command module that cannot be imported fails the command line instead of vanishing from it."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import wmds_service.cli
from wmds_service.cli.command import Command, no_arguments
from wmds_service.cli.registry import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[3]
# every command of this layer, in the order of ``wmds --help`` (``serve`` is api's)
EXPECTED = ("run", "scenarios", "setups", "params", "reproduce", "regress", "sweep", "tire-study",
            "bench", "scenarios-report", "compare-cueing", "sumo-maneuvers", "tune",
            "build-kernels")
NOT_COMMANDS = {"command", "registry", "__main__"}


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(wmds_service.cli.__path__)
                  if m.name not in NOT_COMMANDS)


def test_registry_lists_every_command() -> None:
    assert tuple(c.name for c in COMMANDS) == EXPECTED
    # every module of the package that defines a command is registered, and only once
    modules = _command_modules()
    assert len(modules) == len(EXPECTED)
    registered = {id(c) for c in COMMANDS}
    for name in modules:
        command = importlib.import_module(f"wmds_service.cli.{name}").COMMAND
        assert isinstance(command, Command)
        assert id(command) in registered, name
        assert command.name == name.replace("_", "-")


def test_help_names_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for command in COMMANDS:
        assert f"    {command.name} " in out, command.name
        assert command.help.split()[0] in out


def test_no_command_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main([])
    assert exit_.value.code == 2
    assert "required: command" in capsys.readouterr().err


def test_two_commands_with_one_name_are_refused() -> None:
    twin = Command(name="run", help="another run", add_arguments=no_arguments,
                   run=lambda args: 0)
    with pytest.raises(ValueError, match="'run'"):
        build_parser((*COMMANDS, twin))


@pytest.mark.parametrize("module", _command_modules())
def test_broken_command_module_import_raises(module: str) -> None:
    """A command module that fails to import (here: made unimportable) is an ImportError of
    the whole CLI that names it, not a command silently left out of ``wmds``."""
    code = (f"import sys; sys.modules['wmds_service.cli.{module}'] = None; "
            "from wmds_service.cli.registry import main; main(['--help'])")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, check=False)
    assert proc.returncode == 1, proc.stdout
    assert "ModuleNotFoundError" in proc.stderr
    assert f"wmds_service.cli.{module}" in proc.stderr
    assert "usage: wmds" not in proc.stdout


def _refusing_arguments(parser: object) -> None:
    raise AssertionError("the arguments of a command that was not chosen were built")


def test_only_the_chosen_commands_arguments_are_built() -> None:
    """``wmds run ...`` does not build (import) the other commands' arguments; the chosen
    one gets all of its own, and ``wmds --help`` still builds every command."""
    ran: list[str] = []

    def add_flag(parser: object) -> None:
        parser.add_argument("--flag", type=int, required=True)  # type: ignore[attr-defined]

    cheap = Command(name="cheap", help="a command", add_arguments=add_flag,
                    run=lambda args: ran.append(f"cheap {args.flag}") or 0)
    costly = Command(name="costly", help="another", add_arguments=_refusing_arguments,
                     run=lambda args: 0)
    assert main(["cheap", "--flag", "3"], (cheap, costly)) == 0
    assert ran == ["cheap 3"]
    with pytest.raises(SystemExit) as exit_:
        main(["cheap"], (cheap, costly))  # its own argument is required and checked
    assert exit_.value.code == 2
    with pytest.raises(AssertionError, match="not chosen"):
        main(["--help"], (cheap, costly))


@pytest.mark.parametrize("given, expected", [(None, "1"), ("3", "3")])
def test_the_command_line_runs_numpy_with_one_blas_thread_unless_told(
        given: str | None, expected: str) -> None:
    """The registry's main sets ``OPENBLAS_NUM_THREADS=1`` before any command imports numpy
    (OpenBLAS reads it when it loads), and leaves a value the caller set alone."""
    import os

    code = ("import sys; from wmds_service.cli.registry import main; "
            "assert 'numpy' not in sys.modules; "
            "main(['setups']); import os, numpy; "
            "print(os.environ['OPENBLAS_NUM_THREADS'], 'numpy' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=120, check=True)
    assert proc.stdout.strip().splitlines()[-1] == f"{expected} True"
