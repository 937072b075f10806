"""Errors raised on bad user input: they name the field and, for names, the valid choices."""

from __future__ import annotations

from collections.abc import Sequence


class InputError(ValueError):
    """Bad user input.

    Parameters
    ----------
    field : str
        The offending field (``scenario``, ``setup``, ``params.tire.cornering_stiffness_scale``).
    message : str
        What is wrong.
    choices : sequence of str, optional
        The valid names, where the field takes a name.
    """

    def __init__(self, field: str, message: str, choices: Sequence[str] = ()) -> None:
        self.field = field
        self.message = message
        self.choices = tuple(choices)
        text = f"{field}: {message}"
        if self.choices:
            text += f" (valid: {', '.join(self.choices)})"
        super().__init__(text)


class ScenarioError(ValueError):
    """A scenario could not be found or built (message names the scenario and the cause).

    Defined here, not in :mod:`wmds_service.scenarios.base` (which re-exports it), so the
    command line can catch it without importing the scenario stack."""
