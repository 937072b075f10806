"""``wmds setups``: the four control setups of the paper (kinOLC, dynOLC, kinCLC, dynCLC)."""

from __future__ import annotations

import argparse

from wmds_service.cli.command import Command, no_arguments


def run(args: argparse.Namespace) -> int:
    from wmds_service.control.params import SETUPS

    for s in SETUPS.values():
        print(f"{s.name:7s} {s.description}")
    return 0


COMMAND = Command(name="setups", help="list the control setups", add_arguments=no_arguments,
                  run=run)
