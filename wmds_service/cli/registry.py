"""The ``wmds`` commands, listed explicitly, and the parser and dispatch built from them."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from wmds_service.cli import (
    bench,
    build_kernels,
    compare_cueing,
    params,
    regress,
    reproduce,
    run,
    scenarios,
    scenarios_report,
    setups,
    sumo_maneuvers,
    sweep,
    tire_study,
    tune,
)
from wmds_service.cli.command import Command
from wmds_service.errors import InputError, ScenarioError

# in the order of ``wmds --help``
COMMANDS: tuple[Command, ...] = (
    run.COMMAND,
    scenarios.COMMAND,
    setups.COMMAND,
    params.COMMAND,
    reproduce.COMMAND,
    regress.COMMAND,
    sweep.COMMAND,
    tire_study.COMMAND,
    bench.COMMAND,
    scenarios_report.COMMAND,
    compare_cueing.COMMAND,
    sumo_maneuvers.COMMAND,
    tune.COMMAND,
    build_kernels.COMMAND,
)


def build_parser(commands: Sequence[Command] = COMMANDS,
                 only: str | None = None) -> argparse.ArgumentParser:
    """The ``wmds`` parser with one subparser per command.

    Parameters
    ----------
    commands : sequence of Command
        The commands, in the order of ``wmds --help`` (``api.cli`` passes these plus
        ``serve``).
    only : str, optional
        Add the arguments of this command only; the others get their name and help (what
        ``wmds --help`` and the "invalid choice" error show). Some commands import their
        packages to declare their arguments (``regress``: 0.1 s); ``wmds run`` forks its
        plot process only after parsing.

    Returns
    -------
    argparse.ArgumentParser
        Each subparser's ``func`` default is its command's ``run``.

    Raises
    ------
    ValueError
        Two commands share a name.
    """
    parser = argparse.ArgumentParser(prog="wmds", description="WMDS simulation toolchain")
    sub = parser.add_subparsers(dest="command", required=True)
    seen: set[str] = set()
    for command in commands:
        if command.name in seen:
            raise ValueError(f"two wmds commands are named '{command.name}'")
        seen.add(command.name)
        p = sub.add_parser(command.name, help=command.help, description=command.description)
        if only is None or only == command.name:
            command.add_arguments(p)
        p.set_defaults(func=command.run)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen command; bad input exits with 2, a scenario that
    cannot run (e.g. SUMO failed) with 3."""
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"wmds: error: {exc}", file=sys.stderr)
        return 2
    except ScenarioError as exc:
        print(f"wmds: error: {exc}", file=sys.stderr)
        return 3


def one_blas_thread() -> None:
    """One BLAS thread unless the caller chose otherwise; call before numpy is imported.

    The loop is compiled code and its matrices are small, while OpenBLAS's thread pool cost
    every process ~0.06 s CPU at numpy's import (0.15 vs 0.085 s), and `wmds run`'s
    processes, the service's and the sweep's workers already share the cores (issue #13:
    ``wmds run`` median 1.40 -> 1.32 s wall, 2.59 -> 2.41 s CPU over 10 interleaved pairs).
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main(argv: Sequence[str] | None = None, commands: Sequence[Command] = COMMANDS) -> int:
    """Run ``wmds`` with ``commands`` (default: those of this layer, without ``serve``; the
    ``wmds`` console script is ``api.cli:main``)."""
    one_blas_thread()
    args = list(sys.argv[1:] if argv is None else argv)
    chosen = args[0] if args else None  # the command comes first: `wmds run ...`
    names = {c.name for c in commands}
    return dispatch(build_parser(commands, only=chosen if chosen in names else None), args)
