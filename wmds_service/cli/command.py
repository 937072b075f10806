"""What every ``wmds`` command is, and the argument parsing the commands share."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from wmds_service.errors import InputError


@dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    """One ``wmds`` subcommand.

    Attributes
    ----------
    name : str
        The subcommand as typed (``wmds NAME``).
    help : str
        One line for ``wmds --help``.
    add_arguments : callable
        Adds the command's options to its subparser.
    run : callable
        Runs the command on the parsed arguments; returns the exit status. An
        :class:`~wmds_service.errors.InputError` it raises exits with 2, a
        :class:`~wmds_service.scenarios.base.ScenarioError` with 3.
    description : str, optional
        Longer text for ``wmds NAME --help``.
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str | None = None


def no_arguments(parser: argparse.ArgumentParser) -> None:
    """``add_arguments`` of a command without options."""


def parse_value(raw: str) -> Any:
    """A command-line value: int, else float, else the string itself."""
    raw = raw.strip()
    try:
        return int(raw)
    except ValueError:
        try:
            return float(raw)
        except ValueError:
            return raw


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``key=value`` pairs to a dict; values parse as numbers where they can."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise InputError("--set", f"expected key=value, got '{item}'")
        key, raw = item.split("=", 1)
        out[key.strip()] = parse_value(raw)
    return out


def parse_floats(field: str, raw: str) -> list[float]:
    """A comma-separated list of numbers (``--ki-a 4,8,16``); anything else is an
    :class:`~wmds_service.errors.InputError` naming ``field``."""
    values = []
    for item in raw.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise InputError(field, f"expected comma-separated numbers, got '{raw}'") from None
    return values


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``key=v1,v2,...`` items to a grid of parsed values."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise InputError("--set", f"expected key=v1,v2,..., got '{item}'")
        key, raw = item.split("=", 1)
        grid[key.strip()] = [parse_value(v) for v in raw.split(",") if v.strip()]
    return grid
