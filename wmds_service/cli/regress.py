"""``wmds regress``: a regression suite run and judged (exit code for CI, JUnit, report);
see :mod:`wmds_service.regress.command`."""

from __future__ import annotations

import argparse

from wmds_service.cli.command import Command


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from wmds_service.regress import command

    command.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from wmds_service.regress import command

    return command.run(args)


COMMAND = Command(
    name="regress",
    help="run a regression suite (expectations + baseline; exit 0 pass, 1 regression, "
         "2 bad suite, 3 infrastructure)",
    add_arguments=add_arguments, run=run)
