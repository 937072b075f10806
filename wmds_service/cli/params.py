"""``wmds params``: the parameter keys that ``--set key=value`` accepts."""

from __future__ import annotations

import argparse

from wmds_service.cli.command import Command, no_arguments


def run(args: argparse.Namespace) -> int:
    from wmds_service.runner import parameter_keys

    print("\n".join(parameter_keys()))
    return 0


COMMAND = Command(name="params", help="list overridable parameter keys",
                  add_arguments=no_arguments, run=run)
